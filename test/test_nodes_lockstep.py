"""
Lockstep: the example controller closes the loop with the simulator, deterministically.

The `sim` node (lockstep, real_time_factor 0, recording) and `pd_controller`
run as processes of their own over real DDS, twice; the two recordings,
read back by rosbags, must hold the same messages with the same log times
and the same value in every field, on every topic but diagnostics
(published on the wall clock, so their number and their achieved rate
differ from run to run).  Fields, not raw bytes: the CDR serializer leaves
its alignment padding uninitialised, so equal messages can differ there.
The in-process Simulator, given the commands of such a run, gives the same
messages bit for bit.  Pause, step-N and resume are tried on a node in this
process.
"""
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
from flexbeam_sim import Simulator
from flexbeam_sim.nodes import messages as encoders
import pytest
from rclpy.node import Node
from ros_harness import node_process as _start
from ros_harness import ros_context
from ros_harness import Spinner
from ros_harness import stop_process as _stop
from ros_harness import unique_namespace
from ros_harness import wait_for
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64
from std_msgs.msg import UInt32
from std_srvs.srv import SetBool

REPO = Path(__file__).resolve().parents[1]
STOP = 0.5         # s of simulation time per run
RATE = 1000.0      # Hz: the control period is one model step


def _accepted(diagnostics):
    for status in diagnostics.status:
        if status.name.endswith(': drive'):
            return int({kv.key: kv.value for kv in status.values}['accepted commands'])
    return 0


def record_run(path, ns):
    """One lockstep run to STOP, recorded to `path`; wall seconds it took."""
    with ros_context() as (context, domain):
        probe = Node('probe', context=context, namespace=ns)
        accepted, said = [0], ['nothing']

        def on_diagnostics(m):
            accepted[0] = _accepted(m)
            said[0] = '; '.join(f'{s.name}: {s.message}' for s in m.status)
        probe.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 100)
        spinner = Spinner(context, probe)
        sim = _start(['flexbeam_sim.nodes.sim_node', '--record', str(path), '--ros-args',
                      '-r', f'__ns:={ns}', '-p', 'lockstep:=true', '-p', 'real_time_factor:=0.0',
                      '-p', f'publish_rate:={RATE}', '-p', f'stop_time:={STOP}',
                      '-p', 'scene:=scenes/thesis.yaml', '-p', 'diagnostics_period:=0.05',
                      # explicit: the controller's torques go past the scene's derived step bound
                      '-p', 'max_velocity:=10.0', '-p', 'max_torque:=10.0'],
                     domain)
        controller = _start(['flexbeam_sim.nodes.pd_controller', '--ros-args',
                             '-r', f'__ns:={ns}'], domain)
        try:
            start = time.monotonic()
            steps = int(round(STOP * RATE))
            # every state answered: the command for the state at STOP is in the recording too
            try:
                wait_for(lambda: accepted[0] >= steps + 1, 120,
                         'the controller to answer every state')
            except AssertionError as err:
                raise AssertionError(f'{err}: {accepted[0]} of {steps + 1} taken; the '
                                     f'diagnostics said {said[0]}') from None
            wall = time.monotonic() - start
        finally:
            controller_out = _stop(controller)
            sim_out = _stop(sim)
            spinner.stop()
            probe.destroy_node()
    assert sim.returncode == 0, sim_out
    assert controller.returncode == 0, controller_out
    return wall


def plain(value):
    """Give a deserialized message as nested tuples of plain values, for ==."""
    if hasattr(value, '__dataclass_fields__'):
        return tuple((name, plain(getattr(value, name))) for name in value.__dataclass_fields__)
    if hasattr(value, 'tolist'):
        return tuple(value.tolist()) if getattr(value, 'ndim', 0) else value.tolist()
    if isinstance(value, (list, tuple)):
        return tuple(plain(v) for v in value)
    return value


def messages(path):
    """Give (topic, log time, message as plain values) rows and the messages by topic."""
    rows, typed = [], {}
    with AnyReader([path]) as reader:
        for connection, t, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            rows.append((connection.topic, t, plain(msg)))
            typed.setdefault(connection.topic, []).append(msg)
    return rows, typed


def test_two_lockstep_runs_record_identical_messages(tmp_path):
    ns = unique_namespace('lock')
    first, second = tmp_path / 'first.mcap', tmp_path / 'second.mcap'
    record_run(first, ns)
    record_run(second, ns)
    rows_a, typed = messages(first)
    rows_b, _ = messages(second)
    diag = '/diagnostics'
    kept_a = [r for r in rows_a if r[0] != diag]
    kept_b = [r for r in rows_b if r[0] != diag]
    assert kept_a == kept_b
    steps = int(round(STOP * RATE))
    # one command per control period, each taking effect at the state it answers
    commands = [t for topic, t, _ in kept_a if topic == f'{ns}/hub/cmd_torque']
    states = [t for topic, t, _ in kept_a if topic == f'{ns}/joint_states']
    assert len(states) == steps + 1 and commands == states
    # the loop did close: the hub turned toward the target under the PD torque
    angles = [m.position[0] for m in typed[f'{ns}/joint_states']]
    torques = [m.data for m in typed[f'{ns}/hub/cmd_torque']]
    assert angles[0] == 0.0 and 0.0 < angles[-1] < 0.5
    assert torques[0] > 0.0 and len(set(torques)) > steps // 2


def test_the_in_process_simulator_gives_the_lockstep_run_bit_for_bit(tmp_path):
    ns = unique_namespace('inproc')
    path = tmp_path / 'ros.mcap'
    record_run(path, ns)
    recorded, commands = [], []
    with AnyReader([path]) as reader:
        for connection, t, raw in reader.messages():
            if connection.topic == f'{ns}/hub/cmd_torque':
                commands.append((t, reader.deserialize(raw, connection.msgtype).data))
            elif connection.topic not in ('/diagnostics', f'{ns}/rejected_commands'):
                recorded.append((connection.topic, t, bytes(raw)))
    # the same settings, every step plain as a recording node takes them
    sim = Simulator(scene='scenes/thesis.yaml', lockstep=True, real_time_factor=0.0,
                    publish_rate=RATE, stop_time=STOP, max_velocity=10.0, max_torque=10.0,
                    several_at_once=False)
    ours = []

    def sink(output, stamp_ns, values):
        topic = output.name if output.name.startswith('/') else f'{ns}/{output.name}'
        ours.append((topic, stamp_ns, encoders.encode(output.message, stamp_ns, values,
                                                      sim.settings['frame_id'])))
    sim.sinks.append(sink)
    sim.start()
    for t, torque in commands:
        assert sim.engine.stamp_ns() == t, 'each command answers the state at its log time'
        sim.step(torque=torque)
    assert len(ours) == len(recorded) and len(commands) == int(round(STOP * RATE)) + 1
    assert ours == recorded


def test_pause_step_and_resume(make_sim):
    sim = make_sim(stop_time=0.0)
    node, client_node = sim.node, sim.probe
    pause = client_node.create_client(SetBool, 'sim/pause')
    step = client_node.create_publisher(UInt32, 'sim/step', 10)
    assert pause.wait_for_service(timeout_sec=10)
    assert sim.call(pause, SetBool.Request(data=True)).success
    held = node.simulation_time
    wait_for(lambda: step.get_subscription_count() > 0, 10, 'the step topic')
    dt = node.engine.plant.time_step
    # each step request is the later event that proves the node stood still before it:
    # had it moved while paused, or run past a request, the next one would land further on
    for request, total in ((25, 25), (5, 30)):
        step.publish(UInt32(data=request))
        wait_for(lambda: node.simulation_time >= held + total * dt - 1e-9, 10,
                 f'{total} steps in all')
        assert node.simulation_time == pytest.approx(held + total * dt)
    assert sim.call(pause, SetBool.Request(data=False)).success
    wait_for(lambda: node.simulation_time > held + 1.0, 30, 'the node to run on')


def test_lockstep_waiting_for_a_command_does_not_tick(make_sim):
    # waiting is an event, not a poll: count the ticks that reach the simulator
    sim = make_sim(lockstep=True, stop_time=0.0, publish_rate=100.0)
    node = sim.node
    wait_for(lambda: node.simulator.awaiting, what='lockstep waiting for the first command')
    ticks = []
    tick = node.simulator.tick
    node.simulator.tick = lambda: ticks.append(1) or tick()
    time.sleep(1.0)     # at most a tick or two may be on their way; a poll makes hundreds
    idle_ticks = len(ticks)
    for k in range(1, 4):       # each command still releases its period at once
        sim.cmd_velocity.publish(Float64(data=0.1))
        wait_for(lambda: node.simulation_time >= 0.01 * k - 1e-9 and node.simulator.awaiting,
                 what=f'period {k}')
    assert idle_ticks <= 2, f'{idle_ticks} ticks in 1 s of waiting'
    assert len(ticks) - idle_ticks <= 3 * 2


def test_a_wake_up_keeps_the_timer_on_until_a_tick_has_looked(make_sim):
    # Commands come on the intake's thread: a follow-up that finds the simulator idle
    # must not stop the timer a wake-up (a peer came, a controller left) has just
    # started, before the tick it asked for has run; else that look never happens.
    sim = make_sim(lockstep=True, stop_time=0.0, publish_rate=100.0)
    node = sim.node
    wait_for(lambda: node.simulator.awaiting and node._step_timer.is_canceled(),
             what='lockstep waiting, its timer stopped')
    ticks = []
    tick = node.simulator.tick
    node.simulator.tick = lambda: ticks.append(1) or tick()
    with node.lock:         # the two as one thread and another would make them, back to back
        node._follow_locked(wake=True)
        node._follow_locked()
    wait_for(lambda: ticks, timeout=5, what='the tick the wake-up asked for')
    wait_for(lambda: node._step_timer.is_canceled(), what='the timer stopped again after it')
