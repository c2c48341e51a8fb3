"""
Recording the `sim` node to MCAP, replaying it over DDS, and resimulating it.

Real files, real rclpy/DDS, real subprocesses for the signal tests; no mocks.
The recorded run is made once per module (in-process node, real_time_factor
0, paused by stop_time while commands are delivered, so it is deterministic).
"""
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.nodes import replay_node
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from pulses import pulse
import pytest
from rclpy.node import Node
from ros_harness import SimHarness
from ros_harness import Spinner
from ros_harness import stamp_s
from ros_harness import wait_for
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

REPO = Path(__file__).resolve().parents[1]
OUTPUT_TYPES = {
    'joint_states': 'sensor_msgs/msg/JointState',
    'tip/deflection': 'std_msgs/msg/Float64',
    'hub/torque': 'std_msgs/msg/Float64',
    'beam/marker': 'visualization_msgs/msg/Marker',
    'hub/cmd_velocity': 'std_msgs/msg/Float64',
    'hub/trajectory': 'trajectory_msgs/msg/JointTrajectory',
}
# what only the recording holds, under the node's own name (nothing on the graph has them)
RECORDING_ONLY = {'recording/reset': 'std_msgs/msg/Empty',
                  'recording/rejected_commands': 'std_msgs/msg/String',
                  'recording/follow_joint_trajectory': 'trajectory_msgs/msg/JointTrajectory'}


def env():
    e = dict(os.environ)
    e['PYTHONPATH'] = os.pathsep.join([str(REPO), e.get('PYTHONPATH', '')])
    return e


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """
    Record a run.

    The run holds a velocity command, a refused one, a limit change, a
    trajectory, a reset, and a velocity command after it.
    """
    path = tmp_path_factory.mktemp('rec') / 'run.mcap'
    sim = SimHarness(record=str(path), publish_rate=200.0, max_velocity=10.0, max_torque=10.0)
    try:
        sim.cmd_velocity.publish(Float64(data=0.1))
        sim.cmd_velocity.publish(Float64(data=math.nan))          # refused
        sim.wait_commands(accepted=1, refused=1)
        angle = sim.run_until(0.2).position[0]
        (result,) = sim.set_params(max_velocity=5.0)
        assert result.successful
        sim.trajectory.publish(pulse((0.1, 0.3), (0.05, 0.0), angle))
        sim.wait_commands(accepted=2, refused=1)
        sim.run_until(0.6)
        wait_for(lambda: len(sim.tips) >= 121, what='tip messages before the reset')
        assert sim.reset().success
        sim.cmd_velocity.publish(Float64(data=-0.2))
        sim.wait_commands(accepted=4, refused=1)
        sim.run_until(0.8)
        wait_for(lambda: len(sim.tips) >= 162, what='all tip messages')
        time.sleep(0.1)
        live_tips = list(sim.tips)
        ns = sim.ns
        node = sim.node
        graph = {name for name, _ in [
            *node.get_publisher_names_and_types_by_node('sim', ns),
            *node.get_subscriber_names_and_types_by_node('sim', ns),
            # the command subscriptions' own node (nodes/intake.py)
            *node.get_subscriber_names_and_types_by_node('sim_commands', ns)]}
    finally:
        sim.close()          # destroy_node closes the recording
    return path, ns, live_tips, graph


def test_recording_reads_back_with_rosbags_and_bag_reader(recorded):
    path, ns, live_tips, _ = recorded
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        rows = [(c.topic, t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages()]
    for rel, msg_type in OUTPUT_TYPES.items():
        assert types[f'{ns}/{rel}'] == msg_type, rel
    for rel, msg_type in RECORDING_ONLY.items():
        assert types[f'{ns}/sim/{rel}'] == msg_type, rel
    assert types['/clock'] == 'rosgraph_msgs/msg/Clock'
    assert types['/diagnostics'] == 'diagnostic_msgs/msg/DiagnosticArray'    # absolute
    stamps = [t for _, t, _ in rows]
    assert stamps == sorted(stamps)
    tips = [m.data for topic, _, m in rows if topic == f'{ns}/tip/deflection']
    assert tips == live_tips                # exact: the values received live
    # log time = the message's simulation stamp
    for topic, t, m in rows:
        if topic == f'{ns}/joint_states':
            assert t == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec

    bag = open_bag(path)
    assert not bag.contents.truncated
    assert bag.contents.topics[f'{ns}/tip/deflection'].message_count == len(live_tips)
    assert bag.contents.topics[f'{ns}/hub/cmd_velocity'].message_count == 2
    assert bag.contents.topics[f'{ns}/sim/recording/reset'].message_count == 1
    assert bag.contents.topics[f'{ns}/hub/trajectory'].message_count == 1
    (rejected,) = [m.msg for m in bag.messages([f'{ns}/sim/recording/rejected_commands'])]
    refusal = json.loads(rejected.data)
    assert refusal['topic'] == f'{ns}/hub/cmd_velocity' and 'not finite' in refusal['reason']
    command, _ = list(bag.messages([f'{ns}/hub/cmd_velocity']))
    assert command.msg.data == 0.1 and command.log_time_ns == 10_000_000   # takes effect at HOLD
    params = [d for name, d in bag.contents.metadata if name == 'parameters']
    # at start, then on every change (run_until changes stop_time too)
    assert [json.loads(d['stop_time']) for d in params] == [0.01, 0.2, 0.2, 0.6, 0.8]
    assert [json.loads(d['max_velocity']) for d in params] == [10.0, 10.0, 5.0, 5.0, 5.0]
    assert params[2]['_time_ns'] == str(200_000_000)


def test_the_recording_invents_no_topic_of_the_graph(recorded):
    """
    Every recorded topic is one the node publishes or takes, or under its own recording name.

    `ros2 bag play` publishes every topic of a file: a reset or a refusal on
    a name of the graph (`/reset`, `/rejected_commands`, as recordings had
    them) is a message no node ever sent.
    """
    path, ns, _, graph = recorded
    recorded_topics = set(open_bag(path).contents.topics)
    own = {t for t in recorded_topics if t.startswith(f'{ns}/sim/recording/')}
    assert own == {f'{ns}/sim/{rel}' for rel in RECORDING_ONLY}
    assert recorded_topics - own <= graph, recorded_topics - own - graph
    assert f'{ns}/reset' not in recorded_topics and f'{ns}/rejected_commands' not in graph


def _written_the_old_way(path, ns, out):
    """Copy a recording as older versions laid it out: <ns>/reset, <ns>/rejected_commands."""
    old = {f'{ns}/sim/recording/reset': f'{ns}/reset',
           f'{ns}/sim/recording/rejected_commands': f'{ns}/rejected_commands'}
    with open(path, 'rb') as source, open(out, 'wb') as target:
        reader = make_reader(source)
        writer = McapWriter(target, compression=CompressionType.NONE)
        writer.start(profile='ros2', library='older flexbeam_sim')
        schemas, channels = {}, {}
        summary = reader.get_summary()
        for sid, schema in summary.schemas.items():
            schemas[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        for cid, channel in summary.channels.items():
            channels[cid] = writer.register_channel(old.get(channel.topic, channel.topic),
                                                    channel.message_encoding,
                                                    schemas[channel.schema_id], channel.metadata)
        for record in reader.iter_metadata():
            data = dict(record.metadata)
            if record.name == 'topics':
                data = {k: old.get(v, v) for k, v in data.items()}
            writer.add_metadata(record.name, data)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()
    return out


def test_a_recording_written_the_old_way_still_resimulates_and_replays(recorded, tmp_path):
    path, ns, live_tips, _ = recorded
    old = _written_the_old_way(path, ns, tmp_path / 'old.mcap')
    bag = open_bag(old)
    assert bag.contents.topics[f'{ns}/reset'].message_count == 1
    assert f'{ns}/sim/recording/reset' not in bag.contents.topics
    new, then = replay_node.resimulate(open_bag(path)), replay_node.resimulate(bag)
    assert not then.problems and (then.commands, then.resets) == (new.commands, new.resets) \
        == (4, 1)
    assert then.outputs == new.outputs == 3 * len(live_tips) and then.largest <= 1e-12
    # replay still leaves the recorded commands out, the old reset among them
    assert f'{ns}/reset' in replay_node.command_topics(bag)
    assert f'{ns}/sim/recording/reset' in replay_node.command_topics(open_bag(path))


def test_resimulation_reproduces_the_recorded_outputs(recorded, capsys):
    path, _, live_tips, _ = recorded
    result = replay_node.resimulate(open_bag(path))
    assert not result.problems
    assert result.commands == 4 and result.parameter_changes == 4
    assert result.outputs == 3 * len(live_tips)
    assert result.largest <= 1e-12, result.report()
    assert replay_node.main(['replay', str(path), '--resimulate', '--tolerance', '1e-12']) == 0
    assert 'tip deflection' in capsys.readouterr().out


def test_resimulation_follows_a_fault_and_its_reset(tmp_path, capsys):
    """A run that leaves its validity, is reset and goes on resimulates exactly, all of it."""
    path = tmp_path / 'fault.mcap'
    # explicit limits: the derived ones would refuse the jolt that faults the model
    sim = SimHarness(record=str(path), publish_rate=200.0, stop_time=0.0,
                     max_velocity=10.0, max_torque=10.0)
    try:
        sim.cmd_velocity.publish(Float64(data=5.0))     # bends the beam beyond 10 % of L
        wait_for(lambda: sim.status('model').level == DiagnosticStatus.ERROR, what='model fault')
        sim.cmd_velocity.publish(Float64(data=0.1))     # refused while stopped
        sim.wait_commands(accepted=1, refused=1)
        stopped = float(sim.value('clock', 'simulation time (s)'))
        end = math.ceil((stopped + 0.3) * 200.0) / 200.0
        # held at the reset instant until the command is in: a fast node would
        # otherwise run on to the end before the command arrives
        (result,) = sim.set_params(stop_time=stopped)
        assert result.successful
        assert sim.reset().success
        sim.cmd_velocity.publish(Float64(data=-0.2))
        sim.wait_commands(accepted=3, refused=1)
        (result,) = sim.set_params(stop_time=end)
        assert result.successful
        wait_for(lambda: sim.joint_states and stamp_s(sim.joint_states[-1]) >= end - 1e-9,
                 what='joint_states at the end')
        after_reset = [m for m in sim.joint_states if stamp_s(m) >= stopped - 1e-9]
        assert len(after_reset) >= 55 and any(m.velocity[0] != 0.0 for m in after_reset)
    finally:
        sim.close()
    result = replay_node.resimulate(open_bag(path))
    assert not result.problems, result.report()
    assert (result.faults, result.resets, result.commands) == (1, 1, 3)
    assert result.largest == 0.0, result.report()
    recorded_outputs = sum(open_bag(path).contents.topics[f'{sim.ns}/{t}'].message_count
                           for t in ('tip/deflection', 'hub/torque', 'joint_states'))
    assert result.outputs == recorded_outputs
    assert replay_node.main(['replay', str(path), '--resimulate', '--tolerance', '0']) == 0
    assert '1 validity faults' in capsys.readouterr().out


def test_replay_over_dds_is_received(recorded, ros):
    path, ns, live_tips, _ = recorded
    context, domain = ros
    probe = Node('replay_probe', context=context)
    got, clocks = [], []
    probe.create_subscription(Float64, f'{ns}/tip/deflection', lambda m: got.append(m.data), 1000)
    probe.create_subscription(Clock, '/clock', clocks.append, 1000)
    spinner = Spinner(context, probe)
    try:
        e = env()
        e['ROS_DOMAIN_ID'] = str(domain)
        result = subprocess.run(
            [sys.executable, '-m', 'flexbeam_sim.nodes.replay_node', str(path), '--rate', '2',
             '--topics', 'tip/deflection', '--clock', '--wait-subscribers', '15',
             '--delay', '0.3'],
            capture_output=True, text=True, timeout=30, env=e, cwd=REPO)
        assert result.returncode == 0, result.stderr
        wait_for(lambda: len(got) >= len(live_tips), timeout=5,
                 what=f'replayed tips (got {len(got)} of {len(live_tips)}, {len(clocks)} clocks)')
        assert got == live_tips
        assert clocks
        times = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
        assert times == sorted(times) and times[-1] == pytest.approx(0.8)
    finally:
        spinner.stop()
        probe.destroy_node()


def _recording_sim(path, ns):
    return subprocess.Popen(
        [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--record', str(path),
         '--ros-args', '-r', f'__ns:={ns}', '-p', 'real_time_factor:=1.0',
         '-p', 'publish_rate:=200.0'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env(), cwd=REPO)


def _wait_recording(path, min_messages=150):
    """
    Wait until the flushed part of a live recording holds min_messages.

    A loaded machine may take long to get there; a size in bytes would count the schemas.
    """
    def flushed():
        try:
            return open_bag(path).contents.message_count
        except BagError:         # not created yet, or the header not yet written
            return 0
    wait_for(lambda: flushed() >= min_messages, timeout=60, what='recorded chunks')


def test_sigterm_finalises_the_file(tmp_path):
    path = tmp_path / 'term.mcap'
    child = _recording_sim(path, f'/term{os.getpid()}')
    try:
        _wait_recording(path)
        child.send_signal(signal.SIGTERM)
        out, _ = child.communicate(timeout=15)
    finally:
        child.kill()
    assert child.returncode == 0, out
    bag = open_bag(path)
    assert not bag.contents.truncated and bag.contents.message_count > 100
    with AnyReader([path]) as reader:        # summary present: rosbags reads it
        assert reader.message_count == bag.contents.message_count


def test_sigkill_leaves_what_was_flushed_readable(tmp_path, capsys):
    path = tmp_path / 'kill.mcap'
    child = _recording_sim(path, f'/kill{os.getpid()}')
    try:
        _wait_recording(path)
        time.sleep(0.7)
        child.send_signal(signal.SIGKILL)
        child.communicate(timeout=15)
    finally:
        child.kill()
    bag = open_bag(path)
    assert bag.contents.truncated and bag.contents.message_count > 100
    assert 'cut off' in bag.contents.describe()
    # what remains resimulates exactly (wall-clock stamps, origin recorded)
    assert replay_node.main(['replay', str(path), '--resimulate', '--tolerance', '1e-12']) == 0
    captured = capsys.readouterr()
    assert 'recovered' in captured.out and 'cut off' in captured.err


def test_errors_exit_non_zero_with_a_reason(tmp_path, recorded, capsys):
    not_mcap = tmp_path / 'notes.mcap'
    not_mcap.write_text('not a recording\n')
    assert replay_node.main(['replay', str(not_mcap)]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err
    assert replay_node.main(['replay', str(tmp_path / 'absent.mcap')]) == 1
    assert 'cannot open' in capsys.readouterr().err
    path, _, _, _ = recorded
    assert replay_node.main(['replay', str(path), '--topics', '/no/such/topic']) == 1
    assert 'has no topic /no/such/topic' in capsys.readouterr().err
    with pytest.raises(BagError):
        replay_node.resimulate(open_bag(_plain_bag(tmp_path)))

    for target, says in [(tmp_path / 'no' / 'dir' / 'x.mcap', 'No such file'),
                         (path, 'file exists')]:         # never overwrites a recording
        result = subprocess.run(
            [sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', '--record', str(target)],
            capture_output=True, text=True, timeout=30, env=env(), cwd=REPO)
        assert result.returncode != 0
        assert says in result.stderr, result.stderr
    assert open_bag(path).contents.message_count > 0


def _plain_bag(tmp_path):
    from flexbeam_sim.bag.writer import McapRecorder
    path = tmp_path / 'plain.mcap'
    with McapRecorder(path) as rec:
        rec.add_topic('/x', Float64)
        rec.write('/x', Float64(data=1.0), 1)
    return path
