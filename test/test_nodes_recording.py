"""
MCAP recording: written by McapRecorder, read back by rosbags and by bag_reader.

Real files in tmp_path, real serialisation; no mocks. Content is compared after
decoding, never as bytes (CDR padding bytes are uninitialised memory).
"""

import dataclasses
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from builtin_interfaces.msg import Duration
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.reader import read_messages
from flexbeam_sim.bag.writer import cdr_length
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.bag.writer import message_type_name
from flexbeam_sim.bag.writer import RecordingError
from geometry_msgs.msg import Point
from mcap.reader import make_reader
import pytest
from rcl_interfaces.msg import Parameter
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Float64
from std_msgs.msg import Header
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
from visualization_msgs.msg import Marker
from wall_clock import Wall
import yaml

# The checkout this test belongs to: the writer subprocess imports flexbeam_sim from it.
REPO = Path(__file__).resolve().parents[1]


# -- sample data ---------------------------------------------------------------
# Values are exact in float32 where the field is float32 (ColorRGBA), so the
# decoded message must equal the original exactly.

def _header(sec):
    return Header(stamp=Time(sec=sec, nanosec=250), frame_id='world')


def sample_messages():
    """(topic, message) pairs covering every type the simulator records."""
    marker = Marker(header=_header(3), ns='beam', id=1, type=Marker.LINE_STRIP,
                    action=Marker.ADD, color=ColorRGBA(r=1.0, g=0.5, a=1.0),
                    points=[Point(x=0.1 * i, y=0.001 * i * i) for i in range(20)])
    marker.scale.x = 0.01
    marker.pose.orientation.w = 1.0
    return [
        ('/hub/cmd_velocity', Float64(data=0.5)),
        ('/hub/cmd_torque', Float64(data=-1.25)),
        ('/tip/deflection', Float64(data=1.5e-3)),
        ('/hub/torque', Float64(data=0.0)),
        ('/notes', String(data='start ✓')),
        ('/notes', String(data='')),
        ('/joint_states', JointState(header=_header(1), name=['hub'], position=[0.25],
                                     velocity=[1.5], effort=[2.0])),
        # Trailing empty float64[]: the case rclpy pads with stray bytes.
        ('/joint_states', JointState(header=_header(1), name=['hub'], position=[0.25],
                                     velocity=[1.5], effort=[])),
        ('/joint_states', JointState(header=_header(1), name=['hub'], position=[0.5])),
        ('/joint_states', JointState()),
        ('/hub/trajectory', JointTrajectory(header=_header(2), joint_names=['hub'], points=[
            JointTrajectoryPoint(positions=[0.0], time_from_start=Duration(sec=0, nanosec=5)),
            JointTrajectoryPoint(positions=[1.0], velocities=[0.5],
                                 time_from_start=Duration(sec=1, nanosec=0)),
        ])),
        ('/hub/trajectory', JointTrajectory()),
        ('/beam/marker', marker),
        ('/beam/marker', Marker()),
        ('/clock', Clock(clock=Time(sec=1, nanosec=500))),
        ('/diagnostics', DiagnosticArray(header=_header(4), status=[DiagnosticStatus(
            level=DiagnosticStatus.WARN, name='sim', message='overrun',
            hardware_id='flexbeam', values=[KeyValue(key='real_time_factor', value='0.98')])])),
        ('/diagnostics', DiagnosticArray()),
        ('/parameter_events', ParameterEvent(stamp=Time(sec=5), node='/sim', new_parameters=[
            Parameter(name='time_step', value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=0.001)),
            Parameter(name='gains', value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[1.0, 2.0])),
        ])),
    ]


def plain(value, field_type=''):
    """ROS (rclpy) or rosbags message -> nested dicts/lists of Python scalars."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: plain(getattr(value, name), ftype)
                for name, ftype in value.get_fields_and_field_types().items()}
    if dataclasses.is_dataclass(value):
        # rosbags keeps constants as fields too; ROS fields are lower case, constants upper.
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not f.name.startswith('__') and not f.name.isupper()}
    if isinstance(value, (bytes, bytearray)):
        # rclpy gives byte/octet scalars as 1-byte bytes; rosbags as int.
        return value[0] if field_type in ('octet', 'byte') else list(value)
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [plain(v, field_type.removeprefix('sequence<').rstrip('>')) for v in value]
    return value


def write_samples(path, repeat=3, **recorder_args):
    """Record the samples `repeat` times at increasing times; returns what was written."""
    written = []
    with McapRecorder(path, metadata={'scene': 'default.yaml'}, **recorder_args) as rec:
        for topic, msg in sample_messages():
            rec.add_topic(topic, type(msg))
        rec.write_metadata('parameters', {'time_step': '0.001', 'grid_points': '40'})
        t = 1_000_000_000
        for _ in range(repeat):
            for topic, msg in sample_messages():
                rec.write(topic, msg, t, publish_time_ns=t - 10)
                written.append((topic, message_type_name(type(msg)), t, plain(msg)))
                t += 1_000_000
    return written


def read_with_rosbags(path):
    """Independent reader; AnyReader builds its types from the file's definitions only."""
    with AnyReader([Path(path)]) as reader:
        return [(conn.topic, conn.msgtype, timestamp, plain(reader.deserialize(raw, conn.msgtype)))
                for conn, timestamp, raw in reader.messages()]


# -- round trip ----------------------------------------------------------------

def test_every_type_round_trips_through_rosbags_and_bag_reader(tmp_path):
    path = tmp_path / 'run.mcap'
    written = write_samples(path)

    from_rosbags = read_with_rosbags(path)
    ours = [(m.topic, m.msg_type, m.log_time_ns, plain(m.msg)) for m in read_messages(path)]

    assert from_rosbags == written
    assert ours == written
    times = [t for _, _, t, _ in ours]
    assert times == sorted(times)
    expected_types = {message_type_name(type(msg)) for _, msg in sample_messages()}
    assert {msg_type for _, msg_type, _, _ in ours} == expected_types


def test_stored_messages_have_exact_cdr_length(tmp_path):
    """Each stored payload is as long as rosbags' own encoding of the decoded message."""
    path = tmp_path / 'run.mcap'
    write_samples(path, repeat=1)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with open(path, 'rb') as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            decoded = typestore.deserialize_cdr(message.data, schema.name)
            assert len(message.data) == len(typestore.serialize_cdr(decoded, schema.name)), \
                channel.topic


def test_rclpy_padding_pitfall_is_what_the_recorder_fixes():
    """Check that rclpy appends stray bytes for empty trailing arrays, which rosbags refuses."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    msg = JointState(name=['hub'], position=[0.25], velocity=[1.5], effort=[])
    raw = serialize_message(msg)
    if len(raw) - cdr_length(msg) <= 3:
        pytest.skip('this rclpy no longer over-sizes empty sequences')
    with pytest.raises(Exception, match='size mismatch'):
        typestore.deserialize_cdr(raw, 'sensor_msgs/msg/JointState')
    decoded = typestore.deserialize_cdr(raw[:cdr_length(msg)], 'sensor_msgs/msg/JointState')
    assert decoded.position.tolist() == [0.25] and decoded.effort.tolist() == []


def test_file_is_laid_out_like_rosbag2(tmp_path):
    path = tmp_path / 'run.mcap'
    write_samples(path, repeat=1)
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    typestore = None
    with AnyReader([Path(path)]) as any_reader:
        typestore = any_reader.typestore
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
    joint_state = next(s for s in summary.schemas.values()
                       if s.name == 'sensor_msgs/msg/JointState').data.decode()
    assert joint_state.startswith('# This is a message that holds data')
    assert '\n' + '=' * 80 + '\nMSG: std_msgs/Header\n' in joint_state
    assert '\n' + '=' * 80 + '\nMSG: builtin_interfaces/Time\n' in joint_state
    for channel in summary.channels.values():
        assert channel.message_encoding == 'cdr'
        [qos] = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert (qos['history'], qos['depth'], qos['reliability'], qos['durability']) == \
            ('keep_last', 10, 'reliable', 'volatile')
        # The hash rosbags computes from the stored definition is ROS's own type hash.
        msg_type = summary.schemas[channel.schema_id].name
        assert channel.metadata['topic_type_hash'] == typestore.hash_rihs01(msg_type)

    bag_metadata = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    assert bag_metadata['version'] == 9
    assert bag_metadata['storage_identifier'] == 'mcap'
    assert bag_metadata['message_count'] == len(sample_messages())
    assert {t['topic_metadata']['name'] for t in bag_metadata['topics_with_message_count']} == \
        {topic for topic, _ in sample_messages()}
    assert bag_metadata['custom_data'] == {'scene': 'default.yaml'}
    assert metadata['parameters'] == {'time_step': '0.001', 'grid_points': '40'}


def test_bag_reader_reports_contents_and_sorts_by_log_time(tmp_path):
    path = tmp_path / 'run.mcap'
    with McapRecorder(path) as rec:
        rec.add_topic('/tip/deflection', Float64)
        for t in (30, 10, 20):  # commands can be logged with earlier stamps
            rec.write('/tip/deflection', Float64(data=float(t)), t)
    bag = open_bag(path)
    assert [m.log_time_ns for m in bag.messages()] == [10, 20, 30]
    assert [m.msg.data for m in bag.messages()] == [10.0, 20.0, 30.0]
    contents = bag.contents
    assert not contents.truncated
    assert contents.bytes_read == contents.file_size == path.stat().st_size
    assert (contents.message_count, contents.start_time_ns, contents.end_time_ns) == (3, 10, 30)
    assert contents.topics['/tip/deflection'].msg_type == 'std_msgs/msg/Float64'
    assert contents.topics['/tip/deflection'].message_count == 3


# -- recorder API ----------------------------------------------------------------

def test_unwritable_path_fails_at_construction(tmp_path):
    for bad in (tmp_path / 'no' / 'such' / 'dir' / 'run.mcap', tmp_path):
        with pytest.raises(RecordingError, match=str(bad)):
            McapRecorder(bad)
    existing = tmp_path / 'old.mcap'
    existing.write_bytes(b'keep me')
    with pytest.raises(RecordingError, match='exists'):
        McapRecorder(existing)
    assert existing.read_bytes() == b'keep me'
    McapRecorder(existing, overwrite=True).close()
    assert open_bag(existing).contents.message_count == 0


def test_recorder_refuses_misuse_and_close_is_idempotent(tmp_path):
    rec = McapRecorder(tmp_path / 'run.mcap')
    channel = rec.add_topic('/tip/deflection', Float64)
    assert rec.add_topic('/tip/deflection', Float64) == channel
    with pytest.raises(RecordingError, match='already recorded'):
        rec.add_topic('/tip/deflection', String)
    with pytest.raises(RecordingError, match='not added'):
        rec.write('/unknown', Float64(data=1.0), 1)
    with pytest.raises(RecordingError, match='records std_msgs/msg/Float64'):
        rec.write(channel, String(data='x'), 1)
    with pytest.raises(RecordingError, match='must be str'):
        rec.write_metadata('parameters', {'time_step': 0.001})
    with pytest.raises(RecordingError, match='not a ROS message class'):
        rec.add_topic('/bad', dict)
    rec.write(channel, Float64(data=2.0), 5)
    rec.close()
    rec.close()
    with pytest.raises(RecordingError, match='closed'):
        rec.write(channel, Float64(data=3.0), 6)
    assert [m.msg.data for m in read_messages(tmp_path / 'run.mcap')] == [2.0]


# -- damaged files ---------------------------------------------------------------

def test_missing_topic_raises_naming_available_topics(tmp_path):
    path = tmp_path / 'run.mcap'
    write_samples(path, repeat=1)
    with pytest.raises(BagError) as err:
        read_messages(path, topics=['/tip/deflection', '/no/such/topic'])
    text = str(err.value)
    assert str(path) in text and '/no/such/topic' in text
    assert '/tip/deflection' in text.split('topics present:')[1]
    assert '/joint_states' in text.split('topics present:')[1]
    assert [m.topic for m in read_messages(path, '/clock')] == ['/clock']


def test_non_mcap_files_raise(tmp_path):
    text_file = tmp_path / 'notes.mcap'
    text_file.write_text('hello, this is not a recording\n')
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    for path in (text_file, empty):
        with pytest.raises(BagError, match=f'{path} is not an MCAP file'):
            open_bag(path)
    with pytest.raises(BagError, match='cannot open'):
        open_bag(tmp_path / 'absent.mcap')


def test_corrupted_chunk_is_skipped_and_reported(tmp_path):
    path = tmp_path / 'run.mcap'
    write_samples(path, repeat=1)
    data = bytearray(path.read_bytes())
    offset = data.find('start ✓'.encode())  # a message payload inside the chunk
    assert offset > 0
    data[offset:offset + 5] = b'XXXXX'
    path.write_bytes(bytes(data))
    contents = open_bag(path).contents       # test_bag_damage: the other chunks come back
    assert contents.damage and 'crc' in contents.damage[0][1].lower()
    assert 'damaged' in contents.describe()


def test_corrupted_length_in_finished_file_is_not_mistaken_for_truncation(tmp_path):
    path = tmp_path / 'run.mcap'
    write_samples(path, repeat=1)
    data = bytearray(path.read_bytes())
    data[9:17] = (10**9).to_bytes(8, 'little')  # length of the Header record
    path.write_bytes(bytes(data))
    contents = open_bag(path).contents
    assert not contents.truncated and contents.damage[0][0] == 8


def _chunks(path):
    with open(path, 'rb') as stream:
        return sorted(make_reader(stream).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def test_truncated_file_is_read_up_to_last_complete_chunk(tmp_path):
    full = tmp_path / 'full.mcap'
    written = write_samples(full, repeat=20, chunk_size=2048)
    chunks = _chunks(full)
    assert len(chunks) >= 5
    data = full.read_bytes()

    def recovered(cut):
        part = tmp_path / f'cut_{cut}.mcap'
        part.write_bytes(data[:cut])
        bag = open_bag(part)
        return bag.contents, [(m.topic, m.msg_type, m.log_time_ns, plain(m.msg))
                              for m in bag.messages()]

    for k in (0, 1, len(chunks) // 2, len(chunks) - 1):
        chunk = chunks[k]
        cut = chunk.chunk_start_offset + chunk.chunk_length // 2  # inside chunk k
        contents, messages = recovered(cut)
        expected = [w for w in written
                    if k > 0 and w[2] <= chunks[k - 1].message_end_time]
        assert contents.truncated
        assert messages == expected
        assert contents.message_count == len(expected)
        assert contents.bytes_read <= chunk.chunk_start_offset
        assert contents.file_size == cut
        assert 'cut off' in contents.describe()
        # Metadata is written outside chunks, at once, so a cut file keeps it.
        assert ('parameters', {'time_step': '0.001', 'grid_points': '40'}) in contents.metadata

    # Cut inside the summary: every message is there, the file is still flagged.
    contents, messages = recovered(len(data) - 40)
    assert contents.truncated and messages == written


def test_idle_chunk_is_flushed_by_age(tmp_path):
    """A slow publisher still reaches the file within flush_interval, readable while open."""
    path = tmp_path / 'live.mcap'
    wall = Wall()       # moves only when told: the chunk's age is exact
    with McapRecorder(path, flush_interval=0.25, clock=wall) as rec:
        rec.add_topic('/tip/deflection', Float64)
        rec.write('/tip/deflection', Float64(data=1.0), 1)
        wall.now += 0.125
        rec.write('/tip/deflection', Float64(data=2.0), 2)
        assert open_bag(path).contents.message_count == 0  # younger: still in the open chunk
        wall.now += 0.125
        rec.write('/tip/deflection', Float64(data=3.0), 3)
        contents = open_bag(path).contents
        assert contents.truncated and contents.message_count == 3
    assert not open_bag(path).contents.truncated


WRITER_SCRIPT = """
import sys
from flexbeam_sim.bag.writer import McapRecorder
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

rec = McapRecorder(sys.argv[1], chunk_size=4096, flush_interval=60.0)
rec.add_topic('/joint_states', JointState)
rec.add_topic('/tip/deflection', Float64)
i = 0
while True:
    rec.write('/joint_states', JointState(name=['hub'], position=[float(i)],
                                          velocity=[0.5 * i], effort=[]), 2 * i)
    rec.write('/tip/deflection', Float64(data=-0.25 * i), 2 * i + 1)
    i += 1
"""


def test_sigkilled_writer_leaves_readable_file(tmp_path):
    path = tmp_path / 'killed.mcap'
    script = tmp_path / 'writer.py'
    script.write_text(WRITER_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
    child = subprocess.Popen([sys.executable, str(script), str(path)], env=env)
    try:
        deadline = time.monotonic() + 60
        while not (path.exists() and path.stat().st_size > 40 * 4096):
            assert child.poll() is None, 'writer died by itself'
            assert time.monotonic() < deadline, 'writer produced no chunks'
            time.sleep(0.01)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert child.returncode == -signal.SIGKILL

    bag = open_bag(path)
    contents = bag.contents
    assert contents.truncated
    assert contents.file_size - contents.bytes_read < 2 * 4096  # at most the unfinished chunk
    assert contents.message_count >= 40 * 4096 // 200  # each pair of messages is < 200 bytes
    messages = list(bag.messages())
    assert [m.log_time_ns for m in messages] == list(range(len(messages)))
    for m in messages:
        i = m.log_time_ns // 2
        if m.topic == '/joint_states':
            assert (list(m.msg.position), list(m.msg.velocity), list(m.msg.effort)) == \
                ([float(i)], [0.5 * i], [])
        else:
            assert m.msg.data == -0.25 * i

    # rosbags needs the footer: it refuses the file rather than reading a prefix.
    with pytest.raises(Exception, match='magic'):
        read_with_rosbags(path)
