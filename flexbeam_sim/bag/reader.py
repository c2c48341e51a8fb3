"""Read MCAP recordings (ours or rosbag2's), including ones cut off by a crash.

A file whose writer was killed has no summary and no footer, and usually ends
inside a chunk. We read it front to back with mcap's StreamReader and keep
everything up to the last complete record; `BagContents` says how much that
was. A file that is not MCAP, or whose records are damaged, raises `BagError`.

    bag = open_bag('run.mcap')
    print(bag.contents.describe())
    for topic, msg_type, log_time_ns, msg in bag.messages(['/tip/deflection']):
        ...
"""

from dataclasses import dataclass
from dataclasses import field
import importlib
import os
import struct
from typing import Any, NamedTuple

from mcap.exceptions import McapError
from mcap.exceptions import UnsupportedCompressionError
from mcap.records import Channel
from mcap.records import Header
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import Schema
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

    def describe(self):
        span = ('no messages' if self.message_count == 0 else
                f'{self.message_count} messages from {self.start_time_ns * 1e-9:.3f} s '
                f'to {self.end_time_ns * 1e-9:.3f} s')
        if not self.truncated:
            return f'{self.path}: {span} on {len(self.topics)} topics'
        return (f'{self.path}: file is cut off (no summary); recovered {span} on '
                f'{len(self.topics)} topics from the first {self.bytes_read} of '
                f'{self.file_size} bytes')


class _CutOff(Exception):
    pass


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
    """True if the file ends the way a finished MCAP does (footer + magic)."""
    if size < 8 + _FOOTER_AND_MAGIC:
        return False
    stream.seek(size - _FOOTER_AND_MAGIC)
    tail = stream.read(_FOOTER_AND_MAGIC)
    stream.seek(0)
    return tail.startswith(_FOOTER_START) and tail.endswith(MCAP_MAGIC)


def message_class(type_name):
    """The installed Python class for 'pkg/msg/Type' (or 'pkg/Type')."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts.insert(1, 'msg')
    if len(parts) != 3:
        raise ValueError(f'type name {type_name!r} not understood')
    module = importlib.import_module(f'{parts[0]}.{parts[1]}')
    return getattr(module, parts[2])


class Bag:
    """A scanned MCAP file; messages are decoded only when iterated."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self._schemas = {}
        self._channels = {}
        self._messages = []  # (log_time, channel_id, data), in log-time order after scan
        self.contents = self._scan()

    def messages(self, topics=None):
        """Iterator of BagMessage in log-time order; unknown topics raise BagError now."""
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
            reader = _ExactReader(stream)
            try:
                for record in StreamReader(reader, validate_crcs=True).records:
                    self._take(record, contents)
                    contents.bytes_read = reader.offset
                contents.bytes_read = reader.offset  # the closing magic after the footer
            except _CutOff:
                if finished:  # a finished file cannot end early: a length field is wrong
                    raise BagError(
                        f'{self.path} is corrupt: the record after byte {contents.bytes_read} '
                        f'runs past the end of the file') from None
                contents.truncated = True
            except UnsupportedCompressionError as err:
                raise BagError(f'{self.path}: cannot read its chunks, {err} '
                               f'(install the Python package zstandard or lz4)') from None
            except (McapError, CRCValidationError, struct.error, UnicodeDecodeError,
                    ValueError) as err:
                raise BagError(
                    f'{self.path} is corrupt near byte {reader.offset}: {err}') from None
        self._messages.sort(key=lambda m: m[0])  # stable: file order breaks ties
        self._summarise(contents)
        return contents

    def _take(self, record, contents):
        if isinstance(record, Message):
            if record.channel_id not in self._channels:
                raise McapError(f'message on undeclared channel {record.channel_id}')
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
