"""A peer sets `scene` to hostile files at run time: each refused at once, the node runs on."""
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from flexbeam_sim.nodes.sim_node import SimNode
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import ros_context
from ros_harness import wait_for
from sensor_msgs.msg import JointState

SECRET = 'sk-live-0123456789abcdef'
HANG_GUARD = 60.0    # wall s after which the node is taken to hang: a guard, not a speed bound


class Peer:
    """A sim node and a remote peer (parameter client, joint_states probe) over DDS."""

    def __init__(self, **overrides):
        self._ros = ros_context()
        self.context, self.domain = self._ros.__enter__()
        self.ns = f'/attack{os.getpid()}_{id(self)}'
        self.sim = SimNode(context=self.context, namespace=self.ns, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        self.peer = Node('peer', context=self.context, namespace=self.ns)
        self.states = []
        self.peer.create_subscription(JointState, 'joint_states', self.states.append, 1000)
        self.client = AsyncParameterClient(self.peer, f'{self.ns}/sim')
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.sim)
        self.executor.add_node(self.peer)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        assert self.client.wait_for_services(timeout_sec=20.0)

    def set_scene(self, value):
        """
        Return (successful, reason) of a remote set; fail if it hangs.

        What a refusal may read and allocate is counted in test_model_scene_files.py;
        here the node answers, and runs on (still_publishing).
        """
        end = time.monotonic() + HANG_GUARD
        future = self.client.set_parameters([Parameter('scene', value=str(value))])
        while not future.done():
            assert time.monotonic() < end, f'setting scene {value} stalls the node'
            time.sleep(0.01)
        result = future.result().results[0]
        return result.successful, result.reason

    def still_publishing(self):
        before = len(self.states)
        end = time.monotonic() + 10.0
        while len(self.states) < before + 20:
            assert time.monotonic() < end, 'the node stopped publishing'
            time.sleep(0.01)

    def close(self):
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.sim.destroy_node()
        self.peer.destroy_node()
        self._ros.__exit__(None, None, None)


@pytest.fixture
def peer():
    made = []

    def make(**overrides):
        made.append(Peer(**overrides))
        return made[-1]
    yield make
    for p in made:
        p.close()


def hostile_files(tmp_path):
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    deep = tmp_path / 'deep.yaml'
    deep.write_text('name: ' + '[' * 5000 + ']' * 5000 + '\n')
    laughs = tmp_path / 'laughs.yaml'
    lines = ['l0: &l0 [' + ', '.join(['lol'] * 9) + ']']
    lines += [f'l{i}: &l{i} [' + ', '.join([f'*l{i - 1}'] * 9) + ']' for i in range(1, 8)]
    lines.append('name: [' + ', '.join(['*l7'] * 9) + ']')
    laughs.write_text('\n'.join(lines) + '\n')
    big = tmp_path / 'big.yaml'
    with open(big, 'wb') as f:
        f.truncate(100 * 1024 * 1024)
    secret = tmp_path / 'credentials.yaml'
    secret.write_text(f'api_key: {SECRET}\n')
    return [('/dev/zero', 'a device'), ('/dev/urandom', 'a device'), (fifo, 'a FIFO'),
            (deep, 'nests deeper'), (laughs, 'expands to more than'), (big, 'bytes, more than'),
            (secret, "unknown field 'api_key'")]


def test_hostile_scene_files_are_refused_and_the_node_runs_on(peer, tmp_path):
    p = peer(publish_rate=100.0)
    p.still_publishing()
    for path, reason in hostile_files(tmp_path):
        successful, text = p.set_scene(path)
        assert not successful and reason in text, (path, text)
        assert SECRET not in text and len(text) < 400
        p.still_publishing()
    assert p.sim.engine.fault is None and p.sim.get_parameter('scene').value == 'beam_thesis.yaml'


def test_scene_changes_can_be_locked(peer):
    p = peer(allow_scene_change=False)
    successful, text = p.set_scene('scenes/rayleigh.yaml')
    assert not successful and 'locked' in text
    future = p.client.set_parameters([Parameter('allow_scene_change', value=True)])
    while not future.done():
        time.sleep(0.01)
    assert not future.result().results[0].successful       # read-only: the lock stays
    p.still_publishing()


def test_a_best_effort_publisher_is_reported_in_diagnostics(peer):
    from diagnostic_msgs.msg import DiagnosticArray
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy
    from std_msgs.msg import Float64
    p = peer(diagnostics_period=0.1)
    seen = []
    p.peer.create_subscription(DiagnosticArray, '/diagnostics', seen.append, 100)
    p.peer.create_publisher(Float64, 'hub/cmd_velocity',
                            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    def reported():
        return any(s.name.endswith('commands') and s.level == DiagnosticStatus.WARN
                   and 'incompatible QoS (RELIABILITY)' in s.message
                   for d in list(seen) for s in d.status)
    end = time.monotonic() + 20.0
    while not reported():
        assert time.monotonic() < end, 'the incompatible publisher is not reported'
        time.sleep(0.05)


def test_commands_at_1khz_with_bursts_all_arrive(ros):
    # the node as `ros2 run` starts it (its own process and executor), flooded from here:
    # 1000 commands a second, each second ending with 200 back to back
    from diagnostic_msgs.msg import DiagnosticArray
    from ros_harness import Spinner
    from ros_harness import unique_namespace
    from std_msgs.msg import Float64
    context, domain = ros
    ns = unique_namespace('flood')
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain), 'PYTHONPATH': os.pathsep.join(
        [str(Path(__file__).resolve().parents[1]), os.environ.get('PYTHONPATH', '')])}
    sim = subprocess.Popen([sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--ros-args',
                            '-r', f'__ns:={ns}', '-p', 'diagnostics_period:=0.2'],
                           env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    flood = Node('flood', context=context, namespace=ns)
    seen = {}
    flood.create_subscription(DiagnosticArray, '/diagnostics', lambda m: seen.update(
        {kv.key: kv.value for status in m.status for kv in status.values}), 100)
    publisher = flood.create_publisher(Float64, 'hub/cmd_velocity', 1000)
    spinner = Spinner(context, flood)
    try:
        wait_for(lambda: 'accepted commands' in seen and publisher.get_subscription_count(),
                 timeout=HANG_GUARD, what='the simulator')
        before, sent = int(seen['accepted commands']), 0
        start = time.monotonic()
        for second in range(2):
            for i in range(1000):
                publisher.publish(Float64(data=0.001 * (i % 100)))
                time.sleep(max(0.0, start + second + (i + 1) / 1000 - time.monotonic()))
            for _ in range(200):
                publisher.publish(Float64(data=0.0))
            sent += 1200
        # every one taken: the count reaches what was sent (a lost one never arrives)
        wait_for(lambda: int(seen['accepted commands']) - before >= sent, timeout=HANG_GUARD,
                 what=f'{sent} commands accepted')
        assert int(seen['accepted commands']) - before == sent == 2400
        assert sum(int(v) for k, v in seen.items() if k.startswith('lost on')) == 0
    finally:
        os.killpg(sim.pid, signal.SIGINT)
        try:
            sim.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(sim.pid, signal.SIGKILL)
            sim.wait()
        spinner.stop()
        flood.destroy_node()


def _commands_status(seen):
    return next((s for d in reversed(list(seen)) for s in d.status
                 if s.name.endswith('commands')), None)


def test_the_best_effort_warning_goes_with_the_publisher(peer):
    from diagnostic_msgs.msg import DiagnosticArray
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy
    from std_msgs.msg import Float64
    p = peer(diagnostics_period=0.1)
    seen = []
    p.peer.create_subscription(DiagnosticArray, '/diagnostics', seen.append, 100)
    careless = p.peer.create_publisher(Float64, 'hub/cmd_velocity', QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    wait_for(lambda: (s := _commands_status(seen)) is not None
             and s.level == DiagnosticStatus.WARN, 20, 'the incompatible publisher reported')
    p.peer.destroy_publisher(careless)
    wait_for(lambda: _commands_status(seen).level == DiagnosticStatus.OK, 20,
             'the warning gone with the publisher')
    values = {kv.key: kv.value for kv in _commands_status(seen).values}
    assert values['incompatible QoS on hub/cmd_velocity'].endswith('(RELIABILITY)')
