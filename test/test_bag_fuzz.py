"""
Random damage to a recording: only what the damage touched is lost (bag/reader.py's promise).

A recording laid out as the `sim` node writes it (small chunks, metadata
records between them, the rosbag2 record and the summary at the end) is
damaged in seeded random ways: a flipped bit, a cut at a random length (as a
kill or a full disk leaves it, also with a flip before the cut), and a length
field of a record set to an extreme value (0, 2**63, 2**64 - 1, beyond
`sys.maxsize`, the file's size ...).  For every damaged copy:

- the package reader opens it and reads every message of every chunk the
  damage did not touch, on its topic and with its value, and nothing that was
  not recorded; if it lost anything it says so (damage or cut off);
- every metadata record the damage did not touch is read back as written;
- `recover()` writes a copy that the mcap library's indexed reader (with its
  CRC checks) reads with exactly those messages, and so does the package
  reader; mcap_check.js (Foxglove's reader) reads a sample of the copies.

What "touched" means comes from the mcap library's own reading of the intact
file (the chunk and record offsets), not from the package.  Three layouts:
the recorder's (chunk CRCs), the same with the CRCs zeroed (a writer that
stores none, as rosbag2's fastwrite preset; a damaged chunk may then read
with altered messages, but never more of them than it held), and lz4 chunks
written by the mcap library.  The counts are fixed and the generator seeded,
so a failure reproduces; a case is named by its seed and number.
"""
import io
import json
import os
import random
import subprocess
import sys

from cli_support import mcap_checker
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.recover import recover
from flexbeam_sim.bag.writer import full_message_definition
from flexbeam_sim.bag.writer import McapRecorder
from flexbeam_sim.bag.writer import serialize_exact
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import Message
from mcap.records import Metadata
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64
from std_msgs.msg import String

SEED = 28
FLIPS, CUTS, CUT_AND_FLIP, LENGTHS = 100, 25, 25, 50
CHECKED_BY_NODE = 3          # copies also read by mcap_check.js (a node process each)
TYPES = {'/tip/deflection': Float64, '/sim/recording/rejected_commands': String}
CLASSES = {f'std_msgs/msg/{cls.__name__}': cls for cls in TYPES.values()}
CHANNEL_OPCODE, CHUNK_OPCODE, METADATA_OPCODE = 0x04, 0x06, 0x0C
EXTREMES = (0, 1, 21, 2**31, 2**32 - 1, 2**63 - 1, 2**63, 2**64 - 1, sys.maxsize + 1)


def _value(topic, i):
    return float(i) * 0.5 if TYPES[topic] is Float64 else f'refused {i}'


def _message(topic, i):
    return TYPES[topic](data=_value(topic, i))


def _schedule():
    """(topic, index, log time) of the recording's messages, in writing order."""
    out = []
    for i in range(120):
        out.append(('/tip/deflection', i, 1_000_000_000 + i * 1_000_000))
        if i % 7 == 3:
            out.append(('/sim/recording/rejected_commands', i, 1_000_000_000 + i * 1_000_000))
    return out


def _record_like_the_node(path):
    with McapRecorder(path, chunk_size=1 << 20,
                      metadata={'recorded_by': 'fuzz', 'node': '/sim'}) as rec:
        for topic, cls in TYPES.items():
            rec.add_topic(topic, cls)
        rec.write_metadata('parameters', {'time_step': '0.001', '_time_ns': '0'})
        for n, (topic, i, t) in enumerate(_schedule()):
            rec.write(topic, _message(topic, i), t)
            if n % 9 == 8:
                rec.flush()
            if n % 40 == 39:
                rec.write_metadata('parameters', {'time_step': json.dumps(0.001 + n * 1e-6),
                                                  '_time_ns': str(t)})


def _record_lz4(path):
    with open(path, 'wb') as f:
        writer = Writer(f, chunk_size=600, compression=CompressionType.LZ4)
        writer.start(profile='ros2', library='fuzz')
        ids = {}
        for topic, cls in TYPES.items():
            name = f'std_msgs/msg/{cls.__name__}'
            schema = writer.register_schema(name, 'ros2msg',
                                            full_message_definition(name).encode())
            ids[topic] = writer.register_channel(topic, 'cdr', schema)
        writer.add_metadata('parameters', {'time_step': '0.001'})
        for topic, i, t in _schedule():
            writer.add_message(ids[topic], log_time=t, publish_time=t,
                               data=serialize_exact(_message(topic, i)))
        writer.finish()


def _top_level(data):
    """(start, end, opcode) of every top-level record of an intact file."""
    records, pos = [], 8
    while pos + 9 <= len(data) - 8:
        length = int.from_bytes(data[pos + 1:pos + 9], 'little')
        records.append((pos, pos + 9 + length, data[pos]))
        pos += 9 + length
    return records


class Layout:
    """What the intact file holds, as the mcap library reads it."""

    def __init__(self, data):
        self.data = data
        self.records = _top_level(data)
        self.chunks = {}      # (start, end) -> the chunk's messages {(topic, log time, value)}
        self.metadata = {}    # (start, end) -> (name, {str: str})
        self.declared = {}    # topic -> the (start, end) of each record declaring it
        with io.BytesIO(data) as stream:
            channels = make_reader(stream).get_summary().channels
        for start, end, opcode in self.records:
            body = ReadDataStream(io.BytesIO(data[start + 9:end]))
            if opcode == CHUNK_OPCODE:
                records = breakup_chunk(Chunk.read(body))
                self.chunks[start, end] = {
                    _identity(channels[r.channel_id].topic, r.log_time, r.data)
                    for r in records if isinstance(r, Message)}
                for r in records:
                    if isinstance(r, Channel):
                        self.declared.setdefault(r.topic, []).append((start, end))
            elif opcode == CHANNEL_OPCODE:      # the summary's copy
                self.declared.setdefault(Channel.read(body).topic, []).append((start, end))
            elif opcode == METADATA_OPCODE:
                record = Metadata.read(body)
                self.metadata[start, end] = (record.name, dict(record.metadata))
        self.messages = set().union(*self.chunks.values())
        assert len(self.messages) == len(_schedule()) and len(self.chunks) > 10

    def expected(self, touched, cut=None, crcs=True):
        """
        Return the messages and metadata no damaged byte falls in (ending before `cut`).

        Without chunk CRCs the data section's declaration of a topic is taken
        as it reads, so the summary's copy cannot stand in for a damaged one.
        """
        def intact(span):
            return (not any(span[0] <= at < span[1] for at in touched)
                    and (cut is None or span[1] <= cut))
        # a topic's messages need one of its declarations (the chunk or the summary)
        declared = {t for t, spans in self.declared.items()
                    if (any(map(intact, spans)) if crcs else intact(spans[0]))}
        messages = {m for span, chunk in self.chunks.items() if intact(span)
                    for m in chunk if m[0] in declared}
        lost_room = max((len(m) for span, m in self.chunks.items() if not intact(span)),
                        default=0)
        metadata = [m for span, m in sorted(self.metadata.items()) if intact(span)]
        return messages, metadata, lost_room


def _identity(topic, log_time, data, type_name=None):
    cls = TYPES[topic] if type_name is None else CLASSES[type_name]
    return topic, log_time, deserialize_message(bytes(data), cls).data


def _zero_chunk_crcs(data):
    out = bytearray(data)
    for start, _, opcode in _top_level(data):
        if opcode == CHUNK_OPCODE:
            out[start + 9 + 24:start + 9 + 28] = bytes(4)     # uncompressed_crc
    return bytes(out)


@pytest.fixture(scope='module')
def layouts(tmp_path_factory):
    where = tmp_path_factory.mktemp('fuzz')
    _record_like_the_node(where / 'node.mcap')
    _record_lz4(where / 'lz4.mcap')
    node = (where / 'node.mcap').read_bytes()
    return {'crc': Layout(node), 'no-crc': Layout(_zero_chunk_crcs(node)),
            'lz4': Layout((where / 'lz4.mcap').read_bytes())}


def _length_fields(layout):
    """Offsets and widths of the length fields the reader trusts."""
    fields = []
    for start, end, opcode in layout.records:
        fields.append((start + 1, 8, (start, end)))          # every record's own length
        if opcode == CHUNK_OPCODE:
            at = start + 9 + 28                                # compression string length
            fields.append((at, 4, (start, end)))
            name = int.from_bytes(layout.data[at:at + 4], 'little')
            fields.append((at + 4 + name, 8, (start, end)))    # the records' length
            fields.append((start + 9 + 16, 8, (start, end)))   # uncompressed size
        elif opcode == METADATA_OPCODE:
            fields.append((start + 9, 4, (start, end)))        # name length
            name = int.from_bytes(layout.data[start + 9:start + 13], 'little')
            fields.append((start + 13 + name, 4, (start, end)))  # the map's byte length
    return fields


def _cases(layout, rng):
    """(name, damaged bytes, offsets touched, cut) for the fixed counts of each kind."""
    data = layout.data
    size = len(data)
    for n in range(FLIPS):
        at = rng.randrange(size)
        damaged = bytearray(data)
        damaged[at] ^= 1 << rng.randrange(8)
        yield f'flip {n} at {at}', bytes(damaged), [at], None
    for n in range(CUTS):
        cut = rng.randrange(8, size)
        yield f'cut {n} at {cut}', data[:cut], [], cut
    for n in range(CUT_AND_FLIP):
        cut = rng.randrange(size // 3, size)
        at = rng.randrange(cut)
        damaged = bytearray(data[:cut])
        damaged[at] ^= 1 << rng.randrange(8)
        yield f'cut {n} at {cut}, flip at {at}', bytes(damaged), [at], cut
    fields = _length_fields(layout)
    for n in range(LENGTHS):
        at, width, _ = rng.choice(fields)
        value = rng.choice([*EXTREMES, size, rng.randrange(size), rng.randrange(2**(8 * width))])
        damaged = bytearray(data)
        damaged[at:at + width] = (value % 2**(8 * width)).to_bytes(width, 'little')
        yield f'length {n} at {at} := {value}', bytes(damaged), [at], None


def _read_by_package(path):
    bag = open_bag(path)
    messages = [(m.topic, m.log_time_ns, m.msg.data) for m in bag.messages()]
    return bag.contents, messages


def _read_by_mcap(path):
    """Read messages (and how many do not decode) and metadata with the mcap library."""
    messages, undecodable = [], 0
    with open(path, 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        for schema, channel, m in reader.iter_messages(log_time_order=False):
            try:
                messages.append(_identity(channel.topic, m.log_time, m.data, schema.name))
            except Exception:  # noqa: BLE001 - rclpy's error for bytes that are no message
                undecodable += 1
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
    return messages, undecodable, metadata


def _check(kind, layout, case, where, checker):
    """Hold the promise for one damaged copy; True if mcap_check.js read its recovered copy."""
    name, damaged, touched, cut = case
    path = where / 'damaged.mcap'
    path.write_bytes(damaged)
    expected, metadata, lost_room = layout.expected(touched, cut, crcs=kind != 'no-crc')
    try:
        contents, read = _read_by_package(path)
    except BagError as err:     # without CRCs a damaged declaration may name another type
        assert kind == 'no-crc' and 'not available here' in str(err), f'{name}: {err}'
        assert any(s <= at < e for at in touched for spans in layout.declared.values()
                   for s, e in spans), f'{name}: {err}'
        return False
    undecodable = getattr(contents, 'undecodable', 0)   # (older readers raised instead)
    got = set(read)
    assert len(got) == len(read), f'{name}: a message read twice'
    assert expected <= got, f'{name}: lost {sorted(expected - got)[:3]} ({contents.describe()})'
    invented = got - layout.messages
    if kind == 'no-crc':       # an unchecked chunk may read altered, within its own size,
        recorded = {m[1:] for m in layout.messages}      # or rename the topics it declares
        altered = {m for m in invented if m[1:] not in recorded}
        assert len(altered) <= lost_room, f'{name}: invented {sorted(altered)[:3]}'
    else:
        assert not invented, f'{name}: invented {sorted(invented)[:3]}'
    # without CRCs a damaged chunk can read altered without a sign; beyond it, never
    silent = lost_room if kind == 'no-crc' else 0
    if len(layout.messages - got) > silent:
        assert contents.damage or contents.truncated or undecodable, \
            f'{name}: lost without a word'
    for topic, cls in TYPES.items():
        if any(m[0] == topic for m in got):
            assert contents.topics[topic].msg_type == f'std_msgs/msg/{cls.__name__}', name
            assert contents.topics[topic].message_count >= sum(m[0] == topic for m in got)
    counted = sum(t.message_count for t in contents.topics.values())
    assert counted == len(read) + undecodable, name
    kept_metadata = [m for m in contents.metadata if m[0] != 'rosbag2']
    assert all(m in kept_metadata for m in metadata if m[0] != 'rosbag2'), \
        f'{name}: metadata lost: {kept_metadata}'

    out = where / 'recovered.mcap'
    if out.exists():
        out.unlink()
    result = recover(path, out)
    assert result.messages == len(read) + undecodable, name
    by_mcap, not_decoded, mcap_metadata = _read_by_mcap(out)
    assert sorted(by_mcap) == sorted(read) and not_decoded == undecodable, name
    assert [m for m in mcap_metadata if m[0] != 'rosbag2'] == kept_metadata, name
    assert sorted(_read_by_package(out)[1]) == sorted(read), name
    os.unlink(path)
    if checker is None or undecodable:
        return False
    checked = subprocess.run([*checker, str(out)], capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0, f'{name}: {checked.stdout}{checked.stderr}'
    assert f'messages read={result.messages} ' in checked.stdout, name
    return True


@pytest.mark.parametrize('kind', ['crc', 'no-crc', 'lz4'])
def test_random_damage_costs_only_what_it_touched(kind, layouts, tmp_path):
    checker = mcap_checker()
    node_checks = 0
    for n, case in enumerate(_cases(layouts[kind], random.Random(f'{SEED} {kind}'))):
        wanted = checker if node_checks < CHECKED_BY_NODE and n % 61 == 0 else None
        node_checks += _check(kind, layouts[kind], case, tmp_path, wanted)
    assert checker is None or node_checks == CHECKED_BY_NODE


def main(argv):
    """
    Run every case, stopping at none, and print how many fail and how (for docs/robustness.md).

        PYTHONPATH=CHECKOUT python test/test_bag_fuzz.py [SEED [FLIPS CUTS CUT_AND_FLIP LENGTHS]]
    """
    import collections
    import tempfile
    from pathlib import Path
    global SEED, FLIPS, CUTS, CUT_AND_FLIP, LENGTHS
    if argv:
        SEED = int(argv[0])
    if len(argv) == 5:
        FLIPS, CUTS, CUT_AND_FLIP, LENGTHS = map(int, argv[1:])
    where = Path(tempfile.mkdtemp(prefix='bag_fuzz_'))
    _record_like_the_node(where / 'node.mcap')
    _record_lz4(where / 'lz4.mcap')
    node = (where / 'node.mcap').read_bytes()
    layouts = {'crc': Layout(node), 'no-crc': Layout(_zero_chunk_crcs(node)),
               'lz4': Layout((where / 'lz4.mcap').read_bytes())}
    failures, total = collections.Counter(), 0
    for kind, layout in layouts.items():
        for case in _cases(layout, random.Random(f'{SEED} {kind}')):
            total += 1
            try:
                _check(kind, layout, case, where, None)
            except Exception as err:  # noqa: BLE001 - counted by kind, as the figures need
                failures[kind, type(err).__name__] += 1
    print(f'seed {SEED}: {sum(failures.values())} of {total} cases fail')
    for (kind, error), count in sorted(failures.items()):
        print(f'  {kind}: {count} {error}')


if __name__ == '__main__':
    main(sys.argv[1:])
