"""
Lockstep with the real pd_controller over real DDS: a restarted controller, resets mid-run.

Each command must answer the state it was computed from (docs/realtime.md,
"Lockstep: which command answers which state"): a controller started after
the first one died picks the loop up, and after ~/reset no stale command
circulates.  The simulator and the controllers are processes of their own.
"""
import signal

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim.nodes.pd_controller import PARAMETERS as PD_PARAMETERS
from flexbeam_sim.nodes.pd_controller import PDLaw
import pytest
from rclpy.node import Node
from ros_harness import node_process as _start
from ros_harness import ros_context
from ros_harness import SHORT_LEASE
from ros_harness import Spinner
from ros_harness import stop_process as _stop
from ros_harness import unique_namespace
from ros_harness import wait_for
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

RATE = 200.0       # Hz, the control period
LAW = PDLaw(**{name: default for name, (default, _) in PD_PARAMETERS.items()})


def _sim(ns, domain, *extra):
    return _start(['flexbeam_sim.nodes.sim_node', *extra, '--ros-args', '-r', f'__ns:={ns}',
                   '-p', 'lockstep:=true', '-p', 'real_time_factor:=0.0',
                   '-p', f'publish_rate:={RATE}', '-p', 'scene:=scenes/thesis.yaml',
                   '-p', 'max_velocity:=10.0', '-p', 'max_torque:=10.0'], domain)


def _controller(ns, domain, env=None):
    return _start(['flexbeam_sim.nodes.pd_controller', '--ros-args', '-r', f'__ns:={ns}'],
                  domain, env)


class Probe:
    """The simulation clock as /clock carries it, and ~/reset, from this process."""

    def __init__(self, context, ns):
        self.node = Node('probe', context=context, namespace=ns)
        self.now = 0.0
        self.node.create_subscription(
            Clock, '/clock', lambda m: setattr(self, 'now', m.clock.sec + m.clock.nanosec * 1e-9),
            100)
        self.reset_client = self.node.create_client(Trigger, 'sim/reset')
        self.diagnostics = None
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: setattr(self, 'diagnostics', m), 10)
        self.spinner = Spinner(context, self.node)

    def wait_until(self, t, timeout, what):
        """Wait for the simulation time to pass `t`; a failure says what the simulator said."""
        try:
            wait_for(lambda: self.now > t, timeout, what)
        except AssertionError as err:
            said = [f'{s.name}: {s.message}' for s in
                    (self.diagnostics.status if self.diagnostics else [])]
            raise AssertionError(f'{err}; at {self.now:.3f} s the diagnostics said '
                                 f'{said or "nothing"}') from None

    def reset(self):
        assert self.reset_client.wait_for_service(timeout_sec=30)
        future = self.reset_client.call_async(Trigger.Request())
        wait_for(future.done, 30, 'the reset')
        assert future.result().success

    def close(self):
        self.spinner.stop()
        self.node.destroy_node()


@pytest.mark.parametrize('how', [signal.SIGKILL, signal.SIGINT], ids=['SIGKILL', 'SIGINT'])
def test_a_new_controller_picks_the_loop_up_after_the_first_one_dies(how):
    ns = unique_namespace('restart')
    with ros_context() as (context, domain):
        probe = Probe(context, ns)
        sim = _sim(ns, domain)
        # the simulator hears a SIGKILLed controller leave when its lease runs out: a short one
        first = _controller(ns, domain, SHORT_LEASE)
        second = None
        try:
            probe.wait_until(0.2, 120, 'the loop running with the first controller')
            first.send_signal(how)
            first.wait(timeout=30)
            second = _controller(ns, domain)
            resumed = probe.now
            probe.wait_until(resumed + 0.2, 45,
                             'the simulation time moving on with the second controller')
        finally:
            outs = [_stop(p) for p in (second, first) if p is not None]
            sim_out = _stop(sim)
            probe.close()
    assert sim.returncode == 0, sim_out
    assert outs


def _loop_records(path, ns):
    """Give, per log time: the last joint state, tip, and command recorded there."""
    at = {}
    with AnyReader([path]) as reader:
        for connection, t, raw in reader.messages():
            name = connection.topic[len(ns) + 1:]
            if name in ('joint_states', 'tip/deflection', 'hub/cmd_torque'):
                at.setdefault(t, {})[name] = reader.deserialize(raw, connection.msgtype)
    return at


def test_after_resets_each_period_is_released_by_the_answer_to_its_state(tmp_path):
    ns = unique_namespace('resets')
    path = tmp_path / 'resets.mcap'
    stop = 1.5
    with ros_context() as (context, domain):
        probe = Probe(context, ns)
        sim = _sim(ns, domain, '--record', str(path))
        controller = _controller(ns, domain)
        try:
            for k in range(1, 6):
                probe.wait_until(0.2 * k, 120, f'the loop before reset {k}')
                probe.reset()
            probe.wait_until(stop, 120, 'the loop after the resets')
        finally:
            controller_out = _stop(controller)
            sim_out = _stop(sim)
            probe.close()
    assert sim.returncode == 0, sim_out
    assert controller.returncode == 0, controller_out
    at = _loop_records(path, ns)
    times = sorted(at)
    stale = []
    for t, later in zip(times, times[1:]):
        if 'joint_states' not in at[later]:
            continue
        # the period that ended at `later` was released by the last command at t ...
        here = at[t]
        command = here['hub/cmd_torque'].data
        # ... which must be the answer to the last state published at t
        joint, tip = here['joint_states'], here['tip/deflection']
        if command != LAW.torque(joint.position[0], joint.velocity[0], tip.data):
            stale.append(t)
    assert len(times) > 1.0 * RATE
    assert not stale, f'{len(stale)} of {len(times) - 1} periods released by a stale command'


def test_the_lqr_controller_turns_the_arm_in_lockstep():
    """
    nodes/lqr_controller.py closes the loop over DDS and brings the hub to its target.

    Over 2 s: a 1 s reference asks twice max_torque for its acceleration alone,
    and the saturated loop swung the hub to 0.64 rad.
    """
    ns = unique_namespace('lqr')
    with ros_context() as (context, domain):
        probe = Probe(context, ns)
        angles = []
        probe.node.create_subscription(
            JointState, 'joint_states', lambda m: angles.append(m.position[0]), 100)
        sim = _sim(ns, domain)
        controller = _start(['flexbeam_sim.nodes.lqr_controller', '--ros-args', '-r',
                             f'__ns:={ns}', '-p', f'control_rate:={RATE}',
                             '-p', 'target_angle:=0.5', '-p', 'duration:=2.0'], domain)
        try:
            wait_for(lambda: probe.now > 4.0, 180, 'four simulated seconds of the LQR loop')
        finally:
            controller_out = _stop(controller)
            sim_out = _stop(sim)
            probe.close()
    assert sim.returncode == 0, sim_out
    assert controller.returncode == 0, controller_out
    assert abs(angles[-1] - 0.5) < 0.01 and max(angles) < 0.55
