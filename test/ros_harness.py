"""
The one ROS harness of the node tests: a context on a domain of its own, a sim node and a probe.

conftest.py makes these fixtures (`make_sim`, `ros_context`); test modules
take the fixtures, and the few plain helpers (`wait_for`, `stamp_s`,
`trajectory`) from here.  Domain ids come only from ros_domains.py.

The sim node runs as fast as it can (real_time_factor 0) and is paused with
`stop_time` while a command is delivered, so each run is deterministic; its
namespace holds the process id and a counter, so parallel runs do not hear
each other.
"""
from contextlib import contextmanager
import itertools
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.nodes.sim_node import SimNode
from flexbeam_sim.nodes.spinning import events_executor
from flexbeam_sim.nodes.spinning import spin_until
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_domains import release_domain
from ros_domains import take_domain
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
from visualization_msgs.msg import Marker

HOLD = 0.01        # s of simulation time the node pauses at while a command is delivered
_count = itertools.count()


def wait_for(predicate, timeout=30.0, what='condition'):
    """Return the predicate's first true value, polled; fail after `timeout` wall seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.005)
    raise AssertionError(f'timed out waiting for {what}')


def stamp_s(msg):
    """Return a stamped message's header stamp in seconds."""
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def stamp_ns(msg):
    """Return a stamped message's header stamp in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def unique_namespace(prefix='t'):
    """Return a namespace no other test or process uses."""
    return f'/{prefix}{os.getpid()}_{next(_count)}'


def trajectory(times, velocities=None, positions=None, joint='hub'):
    """Build a one-joint JointTrajectory."""
    msg = JointTrajectory(joint_names=[joint])
    for i, t in enumerate(times):
        point = JointTrajectoryPoint(
            time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9))))
        if velocities is not None:
            point.velocities = [float(velocities[i])]
        if positions is not None:
            point.positions = [float(positions[i])]
        msg.points.append(point)
    return msg


@contextmanager
def ros_context(args=None):
    """
    Yield an initialised rclpy context on a domain of its own; shut down and give it back.

    `args`: the process's command line as rclpy.init takes it (e.g. ROS remappings).
    """
    domain = take_domain()
    context = rclpy.Context()
    rclpy.init(args=args, context=context, domain_id=domain)
    try:
        yield context, domain
    finally:
        rclpy.try_shutdown(context=context)
        release_domain(domain)


@contextmanager
def another_context(domain):
    """Yield another rclpy context on `domain`: another process, as far as DDS can tell."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@contextmanager
def ros_domain():
    """Yield a domain id of its own (for ros2 command-line processes); give it back after."""
    domain = take_domain()
    try:
        yield domain
    finally:
        release_domain(domain)


class Spinner:
    """Nodes of one context spun by an executor in a thread of their own."""

    def __init__(self, context, *nodes):
        self.executor = events_executor(context)
        for node in nodes:
            self.executor.add_node(node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=spin_until, args=(self.executor, self._stop),
                                       daemon=True)
        self.thread.start()

    def add(self, node):
        self.executor.add_node(node)

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=5.0)
        self.executor.shutdown()


class SimHarness:
    """A SimNode and a probe that records everything it publishes, in a context of their own."""

    def __init__(self, rebuilder=None, tapped=False, **params):
        self._context_manager = ros_context()
        self.context, self.domain = self._context_manager.__enter__()
        self.ns = unique_namespace()
        params = {'real_time_factor': 0.0, 'stop_time': HOLD, 'diagnostics_period': 0.05,
                  **params}
        probe = self.probe = Node('probe', context=self.context, namespace=self.ns)
        self.joint_states, self.tips, self.torques, self.clocks, self.markers = [], [], [], [], []
        self.diagnostics = None
        probe.create_subscription(JointState, 'joint_states', self.joint_states.append, 100000)
        probe.create_subscription(Float64, 'tip/deflection',
                                  lambda m: self.tips.append(m.data), 100000)
        probe.create_subscription(Float64, 'hub/torque',
                                  lambda m: self.torques.append(m.data), 100000)
        probe.create_subscription(Clock, '/clock', self.clocks.append, 100000)
        probe.create_subscription(Marker, 'beam/marker', self.markers.append, 100000)
        probe.create_subscription(DiagnosticArray, '/diagnostics',
                                  lambda m: setattr(self, 'diagnostics', m), 10)
        self.cmd_velocity = probe.create_publisher(Float64, 'hub/cmd_velocity', 10)
        self.cmd_torque = probe.create_publisher(Float64, 'hub/cmd_torque', 10)
        self.trajectory = probe.create_publisher(JointTrajectory, 'hub/trajectory', 10)
        self.set_client = probe.create_client(SetParameters, 'sim/set_parameters')
        self.set_atomically_client = probe.create_client(SetParametersAtomically,
                                                         'sim/set_parameters_atomically')
        self.reset_client = probe.create_client(Trigger, 'sim/reset')
        self.node = SimNode(context=self.context, namespace=self.ns, rebuilder=rebuilder,
                            parameter_overrides=[Parameter(name, value=value)
                                                 for name, value in params.items()])
        self.published = []     # with `tapped`: (topic, stamp ns, bytes) of each sent
        if tapped:
            # the stamps of the messages that carry none (tip/deflection), as they go out
            self.node.output_taps.append(self._tap)
        self.spinner = Spinner(self.context, self.node, probe)
        for pub in (self.cmd_velocity, self.cmd_torque, self.trajectory):
            wait_for(lambda: pub.get_subscription_count() > 0, what='command subscription')
        assert self.set_client.wait_for_service(timeout_sec=10.0)
        assert self.set_atomically_client.wait_for_service(timeout_sec=10.0)
        assert self.reset_client.wait_for_service(timeout_sec=10.0)
        wait_for(lambda: self.diagnostics is not None, what='diagnostics')

    def _tap(self, topic, data, stamp_ns):
        if self.node.listeners[topic]:      # what _emit published by, just before
            self.published.append((topic, stamp_ns, data))

    def published_messages(self, topic, msg_type):
        """Give [(stamp ns, message)] sent on `topic` since the tap (`tapped`), in order."""
        return [(stamp, deserialize_message(data, msg_type))
                for name, stamp, data in list(self.published) if name == topic]

    def close(self):
        self.spinner.stop()
        self.node.destroy_node()
        self.probe.destroy_node()
        self._context_manager.__exit__(None, None, None)

    @property
    def marker(self):
        return self.markers[-1] if self.markers else None

    # -- diagnostics ---------------------------------------------------------------
    def status(self, part):
        for status in self.diagnostics.status:
            if status.name.endswith(': ' + part):
                return status
        raise KeyError(part)

    def value(self, part, key):
        return {kv.key: kv.value for kv in self.status(part).values}[key]

    def wait_value(self, part, key, predicate, what=None):
        return wait_for(lambda: predicate(self.value(part, key)), what=what or f'{part} {key}')

    def wait_commands(self, accepted=0, refused=0):
        self.wait_value('drive', 'accepted commands', lambda v: int(v) >= accepted)
        self.wait_value('drive', 'refused commands', lambda v: int(v) >= refused)
        assert int(self.value('drive', 'accepted commands')) == accepted
        assert int(self.value('drive', 'refused commands')) == refused

    # -- services ------------------------------------------------------------------
    def call(self, client, request):
        future = client.call_async(request)
        wait_for(future.done, what='service response')
        return future.result()

    def set_params(self, **params):
        """Set the parameters one by one, as `ros2 param set` does; a result for each."""
        request = SetParameters.Request(parameters=[
            Parameter(n, value=v).to_parameter_msg() for n, v in params.items()])
        return self.call(self.set_client, request).results

    def set_params_atomically(self, **params):
        """Set the parameters in one change (all or none); its one result."""
        request = SetParametersAtomically.Request(parameters=[
            Parameter(n, value=v).to_parameter_msg() for n, v in params.items()])
        return self.call(self.set_atomically_client, request).result

    def reset(self):
        return self.call(self.reset_client, Trigger.Request())

    def commands_so_far(self):
        """
        Give the (accepted, refused) commands once every command sent before has arrived.

        A trajectory for no joint of ours, published now, is refused and counted and changes
        nothing: the later message that shows the earlier ones would have been taken by now.
        """
        refused = int(self.value('drive', 'refused commands'))
        self.trajectory.publish(trajectory([0.0], velocities=[0.0], joint='not_a_joint'))
        self.wait_value('drive', 'refused commands', lambda v: int(v) > refused,
                        what='the marker command refused')
        return (int(self.value('drive', 'accepted commands')),
                int(self.value('drive', 'refused commands')) - 1)

    def show_state_to(self, node, period=0.01):
        """
        Run one publish period so that `node`, subscribed to joint_states, hears the hub.

        A paused simulator publishes nothing; the trajectory node reads the hub's
        angle from joint_states before it sends.  Returns the time it pauses at.
        """
        topic = self.node.resolve_topic_name('joint_states')
        wait_for(lambda: any(i.node_name == node.get_name()
                             for i in self.node.get_subscriptions_info_by_topic(topic)),
                 what='the node subscribed to joint_states')
        wait_for(lambda: self.node.listeners['joint_states'] >= 2, what='the subscription matched')
        t = round(self.node.simulation_time + period, 9)
        self.run_until(t)
        return t

    def run_until(self, t):
        """Resume to simulation time t (a multiple of the publish period) and wait for it."""
        (result,) = self.set_params(stop_time=t)
        assert result.successful, result.reason
        wait_for(lambda: self.joint_states and stamp_s(self.joint_states[-1]) >= t - 1e-9,
                 what=f'joint_states at t = {t}')
        return self.joint_states[-1]


# The environment of a process that DDS takes for gone 2 s after a SIGKILL, not 20 s:
# a Fast DDS participant profile with a short lease (short_lease.xml)
SHORT_LEASE = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(Path(__file__).with_name('short_lease.xml'))}


def node_process(args, domain, env=None):
    """Start `python -m ARGS` in its own process group on ROS domain `domain` (and `env`)."""
    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, **(env or {}), 'ROS_DOMAIN_ID': str(domain),
           'PYTHONPATH': os.pathsep.join([str(repo), os.environ.get('PYTHONPATH', '')])}
    return subprocess.Popen([sys.executable, '-m', *args], env=env, cwd=repo,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def stop_process(process):
    """Stop a node_process with SIGINT to its group (SIGKILL after 20 s); give its output."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
    try:
        out, _ = process.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        out, _ = process.communicate()
    return out
