"""
Read MCAP recordings (ours or rosbag2's), including ones cut off by a crash.

A file whose writer was killed has no summary and no footer, and usually ends
inside a chunk. We read it front to back, record by record, and keep
everything up to the last complete record; a damaged record (a flipped byte:
the chunk's CRC fails, or a length field is wrong) costs only itself, and the
reader goes on with the next intact chunk.  `BagContents` says how much was
read and what was skipped.  A file that is not MCAP raises `BagError`.

    bag = open_bag('run.mcap')
    print(bag.contents.describe())
    for topic, msg_type, log_time_ns, msg in bag.messages(['/tip/deflection']):
        ...
"""

from dataclasses import dataclass
from dataclasses import field
import importlib
import importlib.util
import io
import os
import re
import struct
from typing import Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.exceptions import McapError
from mcap.exceptions import UnsupportedCompressionError
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import Header
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import Schema
from mcap.stream_reader import breakup_chunk
from mcap.stream_reader import CRCValidationError
from mcap.stream_reader import StreamReader
from rclpy.serialization import deserialize_message
import yaml

MCAP_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_START = b'\x02' + (20).to_bytes(8, 'little')  # opcode + fixed footer length
_FOOTER_AND_MAGIC = 9 + 20 + 8


class BagError(ValueError):
    """The file cannot be read as asked; the message names the file and the problem."""


class BagMessage(NamedTuple):
    topic: str
    msg_type: str      # e.g. 'std_msgs/msg/Float64'
    log_time_ns: int
    msg: Any           # the deserialized ROS message


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msg_type: str
    message_count: int
    offered_qos: list  # dicts as rosbag2 writes them; [] when absent


@dataclass
class BagContents:
    """What a file held, and how much of it could be read."""

    path: str
    file_size: int
    bytes_read: int        # end of the last complete record
    truncated: bool        # True when the file ends before its footer
    profile: str = ''
    topics: dict = field(default_factory=dict)      # name -> TopicInfo
    metadata: list = field(default_factory=list)    # (name, {str: str}) in file order
    message_count: int = 0
    start_time_ns: int | None = None
    end_time_ns: int | None = None
    damage: list = field(default_factory=list)   # (byte offset, reason) of each piece skipped
    lost_messages: int = 0     # intact messages whose channel was in a damaged piece

    def describe(self):
        span = ('no messages' if self.message_count == 0 else
                f'{self.message_count} messages from {self.start_time_ns * 1e-9:.3f} s '
                f'to {self.end_time_ns * 1e-9:.3f} s')
        if self.damage:
            where = ', '.join(str(at) for at, _ in self.damage[:5])
            lost = f', {self.lost_messages} messages on undeclared channels' \
                if self.lost_messages else ''
            return (f'{self.path}: damaged; recovered {span} on {len(self.topics)} topics, '
                    f'skipping {len(self.damage)} damaged piece(s) at byte {where}{lost}'
                    + ('; the file is also cut off' if self.truncated else ''))
        if not self.truncated:
            return f'{self.path}: {span} on {len(self.topics)} topics'
        return (f'{self.path}: file is cut off (no summary); recovered {span} on '
                f'{len(self.topics)} topics from the first {self.bytes_read} of '
                f'{self.file_size} bytes')


class _CutOff(Exception):

    def __init__(self, offset=0):
        super().__init__(offset)
        self.offset = offset   # end of the last complete record


_DAMAGE_ERRORS = (McapError, CRCValidationError, struct.error, UnicodeDecodeError, ValueError,
                  KeyError, IndexError, EndOfFile)
_CHUNK = 0x06
_DATA_END = 0x0F
_FOOTER = 0x02


def _parse_record(blob):
    """Return the records in one top-level record's bytes (a chunk's inner ones, CRC checked)."""
    if blob[0] == _CHUNK:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(blob[9:])))
        return list(breakup_chunk(chunk, validate_crc=True))
    records = []
    try:
        for record in StreamReader(io.BytesIO(blob), skip_magic=True).records:
            records.append(record)
    except EndOfFile:
        pass
    if not records and blob[0] not in (0x07, 0x08, 0x0A, 0x0B, 0x0D, 0x0E):
        # only index and statistics records may be dropped: they are rebuilt from the rest
        raise McapError(f'record with opcode {blob[0]:#x} does not parse')
    return records


def iter_records(stream, size, finished, damage):
    """
    Yield the records of an MCAP file (magic already checked), skipping damage.

    Each top-level record is read by its own length and parsed alone, so a
    bad byte inside a chunk costs that chunk only (its CRC tells); the
    reader then goes on with the next record.  When a length field itself is
    damaged, it looks ahead for the next chunk or the data end whose content
    checks out.  `damage` receives (offset, reason) for every piece
    skipped.  A file that ends inside a record without a footer was cut off:
    _CutOff carries the end of the last complete record.
    """
    pos = 8
    while True:
        stream.seek(pos)
        head = stream.read(9)
        if len(head) < 9:
            if finished:
                damage(pos, 'the file ends without its footer')
                return
            raise _CutOff(pos)
        length = int.from_bytes(head[1:], 'little')
        end = pos + 9 + length
        records = None
        if end <= size:
            blob = head + stream.read(length)
            try:
                records = _parse_record(blob)
            except UnsupportedCompressionError:
                raise
            except _DAMAGE_ERRORS as err:
                damage(pos, f'{type(err).__name__}: {str(err)[:120]}')
        elif not finished:
            raise _CutOff(pos)
        else:
            damage(pos, 'a record length runs past the end of the file')
        if records is None:
            pos = _resync(stream, size, pos + 1)
            if pos is None:
                return
            continue
        yield records, end
        if head[0] == _FOOTER:
            return
        pos = end


def _resync(stream, size, start):
    """Return the offset of the next chunk whose CRC checks, or of the data end; None if none."""
    stream.seek(start)
    data = stream.read(size - start)
    data_end = data.find(bytes([_DATA_END]) + (4).to_bytes(8, 'little'))
    i = data.find(bytes([_CHUNK]))
    while i != -1 and (data_end == -1 or i < data_end):
        length = int.from_bytes(data[i + 1:i + 9], 'little')
        if length >= 40 and i + 9 + length <= len(data):
            try:
                _parse_record(data[i:i + 9 + length])
                return start + i
            except _DAMAGE_ERRORS:
                pass
        i = data.find(bytes([_CHUNK]), i + 1)
    return start + data_end if data_end != -1 else None


class _ExactReader:
    """Feeds StreamReader, turning a short read (end of a cut file) into _CutOff."""

    def __init__(self, stream):
        self._stream = stream
        self.offset = 0

    def read(self, size=-1):
        if size is None or size < 0:  # only a damaged length field asks for this
            raise McapError(f'invalid record length at byte {self.offset}')
        data = self._stream.read(size)
        self.offset += len(data)
        if len(data) < size:
            raise _CutOff()
        return data


def _has_footer(stream, size):
    """Tell whether the file ends the way a finished MCAP does (footer + magic)."""
    if size < 8 + _FOOTER_AND_MAGIC:
        return False
    stream.seek(size - _FOOTER_AND_MAGIC)
    tail = stream.read(_FOOTER_AND_MAGIC)
    stream.seek(0)
    return tail.startswith(_FOOTER_START) and tail.endswith(MCAP_MAGIC)


def message_class(type_name):
    """
    Return the installed Python class for 'pkg/msg/Type' (or 'pkg/Type').

    The name comes from the file, so nothing is imported unless it is a
    generated ROS message: an installed package whose msg/__init__.py
    (rosidl's) imports that type.  A schema such as 'this/msg/Zen' never
    reaches importlib.
    """
    parts = type_name.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3 or parts[1] != 'msg' or not all(
            p.isidentifier() and p.isascii() for p in parts):
        raise ValueError(f'type name {type_name[:80]!r} is not a ROS message type (pkg/msg/Type)')
    package, _, name = parts
    spec = importlib.util.find_spec(package)       # a top-level find runs no code
    locations = list(spec.submodule_search_locations or []) if spec is not None else []
    index = next((os.path.join(d, 'msg', '__init__.py') for d in locations
                  if os.path.isfile(os.path.join(d, 'msg', '__init__.py'))), None)
    if index is None:
        raise ImportError(f'{package} is not an installed ROS interface package')
    with open(index, encoding='utf-8', errors='replace') as f:
        generated = re.search(rf'^from {package}\.msg\._\w+ import {name}\b', f.read(), re.M)
    if generated is None:
        raise ImportError(f'{package} has no generated message {name}')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class Bag:
    """A scanned MCAP file; messages are decoded only when iterated."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self._schemas = {}
        self._channels = {}
        self._messages = []  # (log_time, channel_id, data), in log-time order after scan
        self.contents = self._scan()

    def messages(self, topics=None):
        """Iterate BagMessage in log-time order; unknown topics raise BagError now."""
        wanted = self._select(topics)
        classes = {cid: self._class_for(cid) for cid in wanted}
        return self._decode(wanted, classes)

    # -- scanning -----------------------------------------------------------

    def _scan(self):
        try:
            stream = open(self.path, 'rb')
        except OSError as err:
            raise BagError(f'cannot open recording {self.path}: {err.strerror or err}') from err
        with stream:
            size = os.fstat(stream.fileno()).st_size
            head = stream.read(8)
            if head != MCAP_MAGIC:
                what = 'it is empty' if not head else f'it starts with {head!r}'
                raise BagError(f'{self.path} is not an MCAP file ({what})')
            stream.seek(0)
            finished = _has_footer(stream, size)
            contents = BagContents(self.path, size, 0, truncated=False)

            def damaged(at, why):
                contents.damage.append((at, why))
            try:
                for records, end in iter_records(stream, size, finished, damaged):
                    for record in records:
                        self._take(record, contents)
                    contents.bytes_read = end
                if finished and not contents.damage:
                    contents.bytes_read = size    # the closing magic after the footer
            except _CutOff as cut:
                contents.bytes_read = cut.offset
                contents.truncated = True
            except UnsupportedCompressionError as err:
                raise BagError(f'{self.path}: cannot read its chunks, {err} '
                               f'(install the Python package zstandard or lz4)') from None
        self._messages.sort(key=lambda m: m[0])  # stable: file order breaks ties
        self._summarise(contents)
        return contents

    def _take(self, record, contents):
        if isinstance(record, Message):
            # the channel may be declared later (in the summary, when its chunk was damaged)
            self._messages.append((record.log_time, record.channel_id, record.data))
        elif isinstance(record, Channel):
            self._channels[record.id] = record
        elif isinstance(record, Schema):
            self._schemas[record.id] = record
        elif isinstance(record, Metadata):
            contents.metadata.append((record.name, dict(record.metadata)))
        elif isinstance(record, Header):
            contents.profile = record.profile

    def _summarise(self, contents):
        declared = [m for m in self._messages if m[1] in self._channels]
        contents.lost_messages = len(self._messages) - len(declared)
        self._messages = declared
        counts = {}
        for _, channel_id, _ in self._messages:
            counts[channel_id] = counts.get(channel_id, 0) + 1
        for channel_id, channel in self._channels.items():
            contents.topics[channel.topic] = TopicInfo(
                channel.topic, self._type_name(channel_id), counts.get(channel_id, 0),
                _parse_qos(channel.metadata.get('offered_qos_profiles', '')))
        contents.message_count = len(self._messages)
        if self._messages:
            contents.start_time_ns = self._messages[0][0]
            contents.end_time_ns = self._messages[-1][0]

    # -- reading ------------------------------------------------------------

    def _type_name(self, channel_id):
        schema = self._schemas.get(self._channels[channel_id].schema_id)
        return schema.name if schema is not None else ''

    def _select(self, topics):
        by_topic = {channel.topic: cid for cid, channel in self._channels.items()}
        if topics is None:
            return set(by_topic.values())
        if isinstance(topics, str):
            topics = [topics]
        missing = [t for t in topics if t not in by_topic]
        if missing:
            present = ', '.join(sorted(by_topic)) or 'none'
            raise BagError(f'{self.path} has no topic {", ".join(missing)}; '
                           f'topics present: {present}')
        return {by_topic[t] for t in topics}

    def _class_for(self, channel_id):
        channel = self._channels[channel_id]
        type_name = self._type_name(channel_id)
        if channel.message_encoding != 'cdr':
            raise BagError(f'{self.path}: topic {channel.topic} is encoded as '
                           f'{channel.message_encoding!r}, only cdr is supported')
        try:
            return message_class(type_name)
        except (ImportError, AttributeError, ValueError) as err:
            raise BagError(f'{self.path}: topic {channel.topic} has type {type_name!r}, '
                           f'which is not available here ({err})') from None

    def _decode(self, wanted, classes):
        for log_time, channel_id, data in self._messages:
            if channel_id not in wanted:
                continue
            topic = self._channels[channel_id].topic
            try:
                msg = deserialize_message(data, classes[channel_id])
            except Exception as err:  # rclpy raises bare RuntimeErrors here
                raise BagError(f'{self.path}: message on {topic} at {log_time} ns does not '
                               f'decode as {self._type_name(channel_id)}: {err}') from None
            yield BagMessage(topic, self._type_name(channel_id), log_time, msg)


def _parse_qos(text):
    if not text:
        return []
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return profiles if isinstance(profiles, list) else []


def open_bag(path):
    """Scan path and return a Bag; raises BagError if it is not a readable MCAP file."""
    return Bag(path)


def read_messages(path, topics=None):
    """(topic, msg_type, log_time_ns, msg) for the file's messages in log-time order."""
    return open_bag(path).messages(topics)
