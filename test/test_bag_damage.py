"""Damaged and hostile recordings: intact chunks recovered, foreign schemas never imported."""
import subprocess
import sys

from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.recover import recover
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.nodes.replay_node import main
from flexbeam_sim.nodes.replay_node import parse_args
from mcap.reader import make_reader
from mcap.writer import Writer
import pytest
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64

PER_CHUNK, CHUNKS = 50, 6


def record(path):
    with McapRecorder(path) as rec:
        rec.add_topic('/tip/deflection', Float64)
        for i in range(PER_CHUNK * CHUNKS):
            rec.write('/tip/deflection', Float64(data=float(i)), 1_000_000_000 + i * 1_000_000)
            if (i + 1) % PER_CHUNK == 0:
                rec.flush()


def chunk_indexes(path):
    with open(path, 'rb') as stream:
        return sorted(make_reader(stream).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def messages_in(index, path):
    values = [m.msg.data for m in open_bag(path).messages()]
    first = (index.message_start_time - 1_000_000_000) // 1_000_000
    last = (index.message_end_time - 1_000_000_000) // 1_000_000
    return values, int(last - first + 1)


def flip(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x40
    path.write_bytes(bytes(data))


@pytest.fixture
def damaged(tmp_path):
    path = tmp_path / 'run.mcap'
    record(path)
    indexes = [c for c in chunk_indexes(path) if c.message_end_time >= 1_000_000_000]
    assert len(indexes) >= CHUNKS - 1
    return path, indexes


def test_a_flipped_byte_in_a_chunk_costs_that_chunk_only(damaged):
    path, indexes = damaged
    hit = indexes[2]
    flip(path, hit.chunk_start_offset + hit.chunk_length // 2)
    bag = open_bag(path)
    assert len(bag.contents.damage) == 1
    assert bag.contents.damage[0][0] == hit.chunk_start_offset
    assert 'damaged' in bag.contents.describe()
    lost = (hit.message_end_time - hit.message_start_time) // 1_000_000 + 1
    values = [m.msg.data for m in bag.messages()]
    assert len(values) == PER_CHUNK * CHUNKS - lost
    first_lost = (hit.message_start_time - 1_000_000_000) // 1_000_000
    assert values == [float(i) for i in range(PER_CHUNK * CHUNKS)
                      if not first_lost <= i < first_lost + lost]


def test_a_flipped_byte_in_a_length_field_is_resynchronised(damaged):
    path, indexes = damaged
    hit = indexes[1]
    flip(path, hit.chunk_start_offset + 8)          # the top byte of the chunk's length
    bag = open_bag(path)
    assert bag.contents.damage
    values = [m.msg.data for m in bag.messages()]
    # everything after the damaged chunk is back
    first_after = (indexes[2].message_start_time - 1_000_000_000) // 1_000_000
    assert [float(i) for i in range(first_after, PER_CHUNK * CHUNKS)] == \
        [v for v in values if v >= first_after]


def test_recover_writes_the_intact_chunks_for_an_independent_reader(damaged, tmp_path):
    path, indexes = damaged
    hit = indexes[3]
    flip(path, hit.chunk_start_offset + hit.chunk_length // 2)
    out = tmp_path / 'recovered.mcap'
    result = recover(path, out)
    expected = len(list(open_bag(path).messages()))
    assert result.messages == expected > 0
    with AnyReader([out]) as reader:
        assert sum(1 for _ in reader.messages()) == expected


@pytest.mark.ros      # the replay node's process
def test_a_schema_naming_a_python_module_is_never_imported(tmp_path):
    path = tmp_path / 'zen.mcap'
    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start(profile='ros2')
        schema = writer.register_schema('this/msg/Zen', 'ros2msg', b'float64 data')
        channel = writer.register_channel('/zen', 'cdr', schema)
        writer.add_message(channel, log_time=1, data=b'\x00\x01\x00\x00' + bytes(8),
                           publish_time=1)
        writer.finish()
    run = subprocess.run(     # conftest gives the process (and its children) a domain
        [sys.executable, '-m', 'flexbeam_sim.nodes.replay_node', str(path), '--rate', '0'],
        capture_output=True, text=True, timeout=60)
    assert 'Beautiful is better than ugly' not in run.stdout + run.stderr
    assert run.returncode == 1 and 'not an installed ROS interface package' in run.stderr


@pytest.mark.parametrize('argv, message', [
    (['run.mcap', '--start', 'nan'], '--start must be a finite number'),
    (['run.mcap', '--start', 'inf'], '--start must be a finite number'),
    (['run.mcap', '--delay', 'nan'], '--delay must be a finite number'),
    (['run.mcap', '--resimulate', '--tolerance', 'nan'], 'a NaN tolerance would pass'),
    (['run.mcap', '--start', '1e300'], '--start 1e+300 is more than the 9.22337e+09'),
    (['run.mcap', '--delay', '1e300'], '--delay 1e+300 is more than the 86400'),
    (['run.mcap', '--wait-subscribers', '1e20'], '--wait-subscribers 1e+20 is more than'),
])
def test_replay_refuses_non_finite_options(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        parse_args(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.ros      # the sim node's process
@pytest.mark.parametrize('flag', [['--record'], ['--record='], ['--record', '--ros-args']])
def test_sim_record_without_a_file_is_refused(flag):
    run = subprocess.run([sys.executable, '-m', 'flexbeam_sim.nodes.sim_node', *flag],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and '--record' in run.stderr, run.stderr
    assert 'needs a file name' in run.stderr or 'expected one argument' in run.stderr


def test_a_damaged_parameters_record_is_a_clear_error(tmp_path, capsys):
    """MCAP metadata has no checksum: a flip there reads altered, and must not be a traceback."""
    path = tmp_path / 'altered.mcap'
    with McapRecorder(path) as rec:
        rec.add_topic('/tip/deflection', Float64)
        rec.write_metadata('topics', {'tip/deflection': '/tip/deflection'})
        rec.write_metadata('parameters', {'time_step': '0.00!', '_time_ns': '0',
                                          '_accepted_before': '0', '_origin_ns': '0'})
        rec.write('/tip/deflection', Float64(data=1.0), 1_000_000)
    assert main(['replay', str(path), '--resimulate']) == 1
    assert 'parameters record 1 is damaged (JSONDecodeError' in capsys.readouterr().err
