"""
`replay --recover IN OUT` (bag/recover.py): a cut-off recording made whole again.

A recording is cut inside a chunk, as a hard kill leaves it; the copy must
open in the indexed readers that refuse the cut file (rosbags, the mcap
library's seeking reader) and hold every message the project's own reader
recovers, with the same times and bytes.  (The CLI tests also SIGKILL a
real `ros2 run flexbeam_sim sim` and check the copy with Foxglove's decoder.)
"""
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.recover import recover
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.nodes import replay_node
from mcap.reader import make_reader
import pytest
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
import yaml


def _recording(path, count=3000):
    with McapRecorder(path, chunk_size=4096, metadata={'node': '/rec'}) as rec:
        rec.add_topic('/tip/deflection', Float64)
        rec.add_topic('/joint_states', JointState)
        rec.write_metadata('parameters', {'time_step': '0.001'})
        for i in range(count):
            rec.write('/tip/deflection', Float64(data=0.5 * i), 1000 + 2 * i, 7 + 2 * i)
            rec.write('/joint_states', JointState(position=[0.1 * i]), 1001 + 2 * i)
    return path


def _cut(path, fraction):
    data = path.read_bytes()
    cut = path.with_name('cut.mcap')
    cut.write_bytes(data[:int(len(data) * fraction)])
    return cut


def _rosbags_messages(path):
    with AnyReader([path]) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_a_cut_recording_becomes_a_complete_indexed_copy(tmp_path):
    cut = _cut(_recording(tmp_path / 'full.mcap'), 0.6)
    with pytest.raises(Exception, match='magic'):      # what the issue saw
        _rosbags_messages(cut)
    survived = open_bag(cut)
    assert survived.contents.truncated
    expected = [(m.topic, m.log_time_ns) for m in survived.messages()]
    assert len(expected) > 1000

    out = tmp_path / 'recovered.mcap'
    result = recover(cut, out)
    assert result.was_cut_off and result.messages == len(expected)
    text = result.describe()
    assert f'recovered {len(expected)} messages on 2 topics' in text
    assert f'of {cut.stat().st_size} bytes' in text and 'lost' in text

    copy = open_bag(out)
    assert not copy.contents.truncated
    assert [(m.topic, m.log_time_ns) for m in copy.messages()] == expected
    from_rosbags = _rosbags_messages(out)
    assert [(topic, t) for topic, t, _ in from_rosbags] == expected
    # the mcap library's indexed reader: summary, statistics, chunk indexes, publish times
    with open(out, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(expected)
        assert summary.chunk_indexes
        tips = [(m.log_time, m.publish_time, m.sequence)
                for _, c, m in reader.iter_messages(topics=['/tip/deflection'])]
        assert tips[:2] == [(1000, 7, 1), (1002, 9, 2)]
        names = [m.name for m in reader.iter_metadata()]
    assert names == ['flexbeam_sim', 'parameters', 'rosbag2']
    bag2 = yaml.safe_load(dict(copy.contents.metadata)['rosbag2']['serialized_metadata'])
    assert bag2['message_count'] == len(expected)
    assert bag2['custom_data'] == {'node': '/rec'}


def test_a_complete_recording_is_copied_whole(tmp_path):
    full = _recording(tmp_path / 'full.mcap', count=50)
    result = recover(full, tmp_path / 'copy.mcap')
    assert not result.was_cut_off and result.messages == 100
    assert 'was complete' in result.describe()
    assert _rosbags_messages(tmp_path / 'copy.mcap') == _rosbags_messages(full)


def test_recover_never_overwrites_and_says_why(tmp_path, capsys):
    full = _recording(tmp_path / 'full.mcap', count=5)
    with pytest.raises(BagError, match='is the recording itself'):
        recover(full, full)
    other = tmp_path / 'other.mcap'
    other.write_bytes(b'keep')
    assert replay_node.main(['replay', '--recover', str(full), str(other)]) == 1
    assert 'the file exists' in capsys.readouterr().err and other.read_bytes() == b'keep'
    not_mcap = tmp_path / 'notes.txt'
    not_mcap.write_text('hello')
    assert replay_node.main(['replay', '--recover', str(not_mcap), str(tmp_path / 'x.mcap')]) == 1
    assert 'not an MCAP file' in capsys.readouterr().err
    assert not (tmp_path / 'x.mcap').exists()


def test_replay_main_recovers_and_reports(tmp_path, capsys):
    cut = _cut(_recording(tmp_path / 'full.mcap'), 0.5)
    out = tmp_path / 'r.mcap'
    assert replay_node.main(['replay', '--recover', str(cut), str(out)]) == 0
    assert 'recovered' in capsys.readouterr().out
    assert open_bag(out).contents.message_count > 0


def test_replay_leaves_recorded_commands_out_unless_asked(tmp_path, capsys):
    path = tmp_path / 'cmds.mcap'
    with McapRecorder(path) as rec:
        for topic in ('/ns/tip/deflection', '/ns/hub/cmd_velocity'):
            rec.add_topic(topic, Float64)
            rec.write(topic, Float64(data=1.0), 1)
    assert replay_node.command_topics(open_bag(path)) == {'/ns/hub/cmd_velocity'}
    status = replay_node.main(['replay', str(path), '--topics', 'hub/cmd_velocity'])
    assert status == 1
    assert 'add --commands to republish them' in capsys.readouterr().err
