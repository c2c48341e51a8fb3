"""
Read MCAP recordings (ours or rosbag2's), including ones cut off by a crash.

A file whose writer was killed has no summary and no footer, and usually ends
inside a chunk. We read it front to back, record by record, and keep
everything up to the last complete record.  A damaged record costs only
itself: a chunk whose CRC fails, whose decompression fails or whose inner
records do not add up is skipped and the reader goes on with the record after
it; a record whose own length, or a length inside it, is wrong (it asks for
more bytes than its record or the file holds) is skipped by looking ahead for
the next intact chunk, metadata record or data end.  Every length is checked
against the bytes that are there before anything is read, and a record is
read whole only up to MAX_RECORD_BYTES, so no flipped byte can ask for
gigabytes.  The summary at the end repeats the declarations: the ones in the
data section win, the summary's only stand in for declarations a damaged chunk
took with it.  `BagContents` says how much was read and what was skipped.
Only regular files are read (a FIFO or a device is refused before a byte is
read); a file that is not MCAP raises `BagError`.

    bag = open_bag('run.mcap')
    print(bag.contents.describe())
    for topic, msg_type, log_time_ns, msg in bag.messages(['/tip/deflection']):
        ...
"""

from dataclasses import dataclass
from dataclasses import field
import errno
import importlib
import importlib.util
import os
import re
import stat
import struct
from typing import Any, NamedTuple
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.exceptions import UnsupportedCompressionError
from mcap.records import Attachment
from mcap.records import AttachmentIndex
from mcap.records import Channel
from mcap.records import ChunkIndex
from mcap.records import DataEnd
from mcap.records import Footer
from mcap.records import Header
from mcap.records import Message
from mcap.records import MessageIndex
from mcap.records import Metadata
from mcap.records import MetadataIndex
from mcap.records import Schema
from mcap.records import Statistics
from mcap.records import SummaryOffset
from rclpy.serialization import deserialize_message
import yaml

try:
    import lz4.frame as lz4_frame
except ImportError:      # only needed for lz4 chunks
    lz4_frame = None
try:
    import zstandard
except ImportError:      # only needed for zstd chunks
    zstandard = None

MCAP_MAGIC = b'\x89MCAP0\r\n'
# The largest record read whole.  rosbag2 and this package write chunks of
# about a megabyte; a length beyond this is damage, not a record.
MAX_RECORD_BYTES = 256 * 2**20
_WINDOW = 2**20             # bytes looked through at a time for the next intact record
_FOOTER_START = b'\x02' + (20).to_bytes(8, 'little')  # opcode + fixed footer length
_FOOTER_AND_MAGIC = 9 + 20 + 8

_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_ATTACHMENT, _METADATA, _DATA_END = 0x09, 0x0C, 0x0F
# Every record but a message has a layout fixed by the format: a body it does not use up
# exactly is damage (a length that parses but is wrong would misplace every record after).
_EXACT = {_HEADER: Header.read, _FOOTER: Footer.read, _SCHEMA: Schema.read,
          _CHANNEL: Channel.read, _METADATA: Metadata.read, _DATA_END: DataEnd.read,
          _ATTACHMENT: Attachment.read}
_INDEXES = {0x07: MessageIndex.read, 0x08: ChunkIndex.read, 0x0A: AttachmentIndex.read,
            0x0B: Statistics.read, 0x0D: MetadataIndex.read, 0x0E: SummaryOffset.read}
_RESYNC_TARGETS = re.compile(b'[\x06\x09\x0c\x0f]')   # chunk, attachment, metadata, data end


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
    undecodable: int = 0       # messages skipped by messages() because they did not decode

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


class _Damaged(McapError):
    """A record that does not parse: its length, or a length inside it, is wrong."""


class _ContentDamaged(McapError):
    """A record whose lengths add up but whose content does not (CRC, decompression)."""


_PARSE_ERRORS = (McapError, struct.error, UnicodeDecodeError, ValueError, KeyError,
                 IndexError, OverflowError)


class _Bounded:
    """A record's bytes as a stream that refuses a read past its end (a damaged length)."""

    def __init__(self, data, start=0, end=None):
        self._data = memoryview(data)
        self.pos = start
        self.end = len(self._data) if end is None else end

    @property
    def left(self):
        return self.end - self.pos

    def view(self, size):
        """Return the next `size` bytes without copying them."""
        if size is None or size < 0 or size > self.left:
            raise _Damaged(f'a length field asks for {size} bytes where {self.left} remain')
        self.pos += size
        return self._data[self.pos - size:self.pos]

    def read(self, size=-1):
        return self.view(size).tobytes()


def _exact(read, data, start, end, *args):
    """Parse data[start:end] as one record body; it must use every byte."""
    body = _Bounded(data, start, end)
    record = read(ReadDataStream(body), *args)
    if body.left:
        raise _Damaged(f'{type(record).__name__} record leaves {body.left} bytes unread')
    return record


def _parse_record(blob):
    """Return the records in one top-level record's bytes (a chunk's inner ones)."""
    opcode, end = blob[0], len(blob)
    if opcode == _CHUNK:
        return _chunk_records(blob)
    if opcode in _INDEXES:      # checked, not kept: they are rebuilt from the rest
        _exact(_INDEXES[opcode], blob, 9, end)
        return []
    if opcode == _MESSAGE:
        return [_exact(Message.read, blob, 9, end, end - 9)]
    read = _EXACT.get(opcode)
    if read is None:
        raise _Damaged(f'unknown record opcode {opcode:#04x}')
    record = _exact(read, blob, 9, end)
    if opcode == _ATTACHMENT:
        crc = int.from_bytes(blob[end - 4:end], 'little')
        if crc and zlib.crc32(memoryview(blob)[9:end - 4]) != crc:
            raise _ContentDamaged(f'attachment {record.name[:60]!r} fails its CRC')
    return [record]


def _chunk_records(blob):
    body = _Bounded(blob, 9)
    stream = ReadDataStream(body)
    stream.read(16)                 # the messages' first and last log times: not needed
    size = stream.read8()
    crc = stream.read4()
    compression = stream.read_prefixed_string()
    length = stream.read8()
    if length != body.left:
        raise _Damaged(f'chunk records length {length} where its record holds {body.left}')
    data = body.view(length)
    if compression:
        data = _decompress(compression, data, size)
    if crc and zlib.crc32(data) != crc:
        raise _ContentDamaged(f'chunk CRC {zlib.crc32(data):#010x} where the chunk says '
                              f'{crc:#010x}')
    try:
        return _inner_records(data)
    except _PARSE_ERRORS as err:
        raise _ContentDamaged(f'chunk content: {type(err).__name__}: {str(err)[:100]}') from None


def _decompress(compression, data, size):
    if compression not in ('lz4', 'zstd'):
        raise _ContentDamaged(f'unknown chunk compression {compression[:20]!r}')
    if size > MAX_RECORD_BYTES:
        raise _ContentDamaged(f'chunk says it holds {size} bytes uncompressed, more than the '
                              f'{MAX_RECORD_BYTES} this reader takes')
    if (lz4_frame if compression == 'lz4' else zstandard) is None:
        raise UnsupportedCompressionError(compression)
    try:
        if compression == 'lz4':
            out = lz4_frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
        else:
            out = zstandard.ZstdDecompressor().stream_reader(bytes(data)).read(size + 1)
    except Exception as err:   # noqa: BLE001 - each library has its own error for bad input
        raise _ContentDamaged(f'{compression} chunk does not decompress: {err}') from None
    if len(out) != size:
        raise _ContentDamaged(f'{compression} chunk decompresses to {len(out)} bytes, '
                              f'not the {size} it says')
    return out


def _inner_records(data):
    records, body = [], _Bounded(data)
    stream = ReadDataStream(body)
    while body.left:
        opcode = stream.read1()
        length = stream.read8()
        start = body.pos
        body.view(length)
        if opcode == _MESSAGE:
            records.append(_exact(Message.read, data, start, body.pos, length))
        elif opcode in (_SCHEMA, _CHANNEL):
            records.append(_exact(_EXACT[opcode], data, start, body.pos))
        # any other record inside a chunk is skipped, as the format asks
    return records


def iter_records(stream, size, finished, damage):
    """
    Yield the records of an MCAP file (magic already checked), skipping damage.

    `stream` is an unbuffered binary file.  Each top-level record is read by
    its own length and parsed alone.  A record whose lengths add up but whose
    content does not (a chunk's CRC) costs itself only: the reader goes on
    after it.  A length that is wrong makes the reader look ahead for the next
    record that checks out (_resync).  `damage` receives (offset, reason) for
    every piece skipped.  A file without its footer that holds nothing intact
    after its last complete record was cut off there (a record running past
    the end, zeros, a hole): _CutOff carries that record's end.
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
        if end > size:
            problem = f'a record length ({length} bytes) runs past the end of the file'
        elif length > MAX_RECORD_BYTES:
            problem = (f'a record length of {length} bytes, more than the {MAX_RECORD_BYTES} '
                       f'this reader takes')
        else:
            blob = bytearray(9 + length)
            blob[:9] = head
            try:
                if stream.readinto(memoryview(blob)[9:]) != length:
                    raise _Damaged('the file is shorter than it was a moment ago')
                records = _parse_record(blob)
            except UnsupportedCompressionError:
                raise
            except _ContentDamaged as err:
                damage(pos, str(err))
                pos = end
                continue
            except _PARSE_ERRORS as err:
                problem = f'{type(err).__name__}: {str(err)[:120]}'
            else:
                yield records, end
                if head[0] == _FOOTER:
                    return
                pos = end
                continue
            finally:
                del blob
        found = _resync(stream, size, pos + 1)
        if found is None and not finished:
            # nothing intact after it and no footer: where the writer stopped (what a
            # crash leaves after the last complete record is often zeros or a hole)
            raise _CutOff(pos)
        damage(pos, problem)
        if found is None:
            return
        pos = found


def _resync(stream, size, start):
    """Return the offset of the next record at or after `start` that checks out; None if none."""
    at = start
    while at < size:
        at = _next_data(stream, at)
        if at is None or at >= size:
            return None
        stream.seek(at)
        window = stream.read(min(_WINDOW, size - at))
        if not window:
            return None
        for match in _RESYNC_TARGETS.finditer(window):
            if _checks_out(stream, at + match.start(), size):
                return at + match.start()
        at += len(window)
    return None


def _next_data(stream, at):
    """Return the first offset >= at that is not in a hole of a sparse file (holes are zeros)."""
    try:
        return os.lseek(stream.fileno(), at, os.SEEK_DATA)
    except OSError as err:
        return None if err.errno == errno.ENXIO else at
    except (AttributeError, ValueError):    # no SEEK_DATA here, or not a real file
        return at


def _checks_out(stream, at, size):
    """Tell whether a chunk, attachment, metadata record or data end that reads starts at `at`."""
    stream.seek(at)
    head = stream.read(9 + 48)
    if len(head) < 9:
        return False
    opcode, length = head[0], int.from_bytes(head[1:9], 'little')
    end = at + 9 + length
    if end > size or length > MAX_RECORD_BYTES:
        return False
    if opcode == _DATA_END:
        return length == 4 and _plausible_record_at(stream, end, size)
    if opcode == _CHUNK:   # cheap look at the lengths before the content is read
        if length < 40 or len(head) < 57:
            return False
        name = int.from_bytes(head[37:41], 'little')
        if name > 4 or int.from_bytes(head[41 + name:49 + name], 'little') != length - 40 - name:
            return False
    elif opcode == _METADATA:
        if length < 9 or not 0 < int.from_bytes(head[9:13], 'little') <= length - 8:
            return False
    elif length < 36:       # an attachment's fixed fields
        return False
    stream.seek(at)
    blob = stream.read(9 + length)
    try:
        record = _parse_record(blob)
    except (*_PARSE_ERRORS, UnsupportedCompressionError):
        return False
    if opcode == _CHUNK and int.from_bytes(blob[33:37], 'little'):
        return True            # its CRC matched
    return bool(opcode != _METADATA or record[0].name) and _plausible_record_at(stream, end, size)


def _plausible_record_at(stream, at, size):
    """Tell whether `at` is the end of the file or starts a record of a known kind that fits."""
    if at == size:
        return True
    stream.seek(at)
    head = stream.read(9)
    if at + 8 == size:
        return head == MCAP_MAGIC
    return (len(head) == 9 and 0x01 <= head[0] <= 0x0F
            and at + 9 + int.from_bytes(head[1:], 'little') <= size)


def _has_footer(stream, size):
    """Tell whether the file ends the way a finished MCAP does (footer + magic)."""
    if size < 8 + _FOOTER_AND_MAGIC:
        return False
    stream.seek(size - _FOOTER_AND_MAGIC)
    tail = stream.read(_FOOTER_AND_MAGIC)
    stream.seek(0)
    return tail.startswith(_FOOTER_START) and tail.endswith(MCAP_MAGIC)


def open_regular(path, what='recording'):
    """
    Open a regular file for reading, unbuffered; BagError for anything else.

    Opened without blocking, so a FIFO (with or without a writer) or a device is
    refused by its kind before a byte is read.
    """
    path = os.fspath(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, 'O_CLOEXEC', 0))
    except OSError as err:
        raise BagError(f'cannot open {what} {path}: {err.strerror or err}') from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = ('a directory' if stat.S_ISDIR(mode) else
                    'a FIFO' if stat.S_ISFIFO(mode) else
                    'a socket' if stat.S_ISSOCK(mode) else
                    'a device' if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
                    'not a regular file')
            raise BagError(f'{path}: refused as {what}: it is {kind}, not a regular file')
        os.set_blocking(fd, True)
        return open(fd, 'rb', buffering=0)
    except BaseException:
        os.close(fd)
        raise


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
    """
    A scanned MCAP file; messages are decoded only when iterated.

    With keep_messages=False the scan keeps only counts and times, so its
    memory does not grow with the file (recover() streams the messages in a
    second pass); messages() then raises.
    """

    def __init__(self, path, keep_messages=True):
        self.path = os.fspath(path)
        self.schemas = {}          # id -> Schema, as the data section declares them
        self.channels = {}         # id -> Channel, likewise (the summary fills gaps)
        self._summary_schemas = {}
        self._summary_channels = {}
        self._in_summary = False
        self._keep = keep_messages
        self._messages = []  # (log_time, channel_id, data), in log-time order after scan
        self._counts = {}    # channel id -> [messages, first log time, last log time]
        self.contents = self._scan()

    def messages(self, topics=None):
        """
        Iterate BagMessage in log-time order; unknown topics raise BagError now.

        A message that does not decode as its type (damage where the chunk had
        no CRC) is skipped and counted in contents.undecodable.
        """
        if not self._keep:
            raise BagError(f'{self.path} was scanned without its messages')
        wanted = self._select(topics)
        classes = {cid: self._class_for(cid) for cid in wanted}
        return self._decode(wanted, classes)

    # -- scanning -----------------------------------------------------------

    def _scan(self):
        with open_regular(self.path) as stream:
            size = os.fstat(stream.fileno()).st_size
            head = stream.read(9)
            contents = BagContents(self.path, size, 0, truncated=False)

            def damaged(at, why):
                contents.damage.append((at, why))
            if head[:8] != MCAP_MAGIC:
                if not (len(head) == 9 and head[8] == _HEADER
                        and sum(a != b for a, b in zip(head, MCAP_MAGIC)) == 1):
                    what = 'it is empty' if not head else f'it starts with {head[:8]!r}'
                    raise BagError(f'{self.path} is not an MCAP file ({what})')
                damaged(0, 'a byte of the leading magic is damaged')
            finished = _has_footer(stream, size)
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
            count = self._counts.get(record.channel_id)
            if count is None:
                self._counts[record.channel_id] = [1, record.log_time, record.log_time]
            else:
                count[0] += 1
                count[1] = min(count[1], record.log_time)
                count[2] = max(count[2], record.log_time)
            if self._keep:
                self._messages.append((record.log_time, record.channel_id, record.data))
        elif isinstance(record, Channel):
            target = self._summary_channels if self._in_summary else self.channels
            target.setdefault(record.id, record)
        elif isinstance(record, Schema):
            target = self._summary_schemas if self._in_summary else self.schemas
            target.setdefault(record.id, record)
        elif isinstance(record, Metadata):
            contents.metadata.append((record.name, dict(record.metadata)))
        elif isinstance(record, Header):
            contents.profile = record.profile
        elif isinstance(record, DataEnd):
            self._in_summary = True

    def _summarise(self, contents):
        # the summary's copies stand in only for declarations lost with a damaged chunk
        for cid in self._counts:
            if cid not in self.channels and cid in self._summary_channels:
                self.channels[cid] = self._summary_channels[cid]
        for channel in self.channels.values():
            sid = channel.schema_id
            if sid not in self.schemas and sid in self._summary_schemas:
                self.schemas[sid] = self._summary_schemas[sid]
        contents.lost_messages = sum(c[0] for cid, c in self._counts.items()
                                     if cid not in self.channels)
        self._messages = [m for m in self._messages if m[1] in self.channels]
        for channel_id, channel in self.channels.items():
            contents.topics.setdefault(channel.topic, TopicInfo(
                channel.topic, self._type_name(channel_id),
                self._counts.get(channel_id, [0])[0],
                _parse_qos(channel.metadata.get('offered_qos_profiles', ''))))
        declared = [c for cid, c in self._counts.items() if cid in self.channels]
        contents.message_count = sum(c[0] for c in declared)
        if declared:
            contents.start_time_ns = min(c[1] for c in declared)
            contents.end_time_ns = max(c[2] for c in declared)

    # -- reading ------------------------------------------------------------

    def _type_name(self, channel_id):
        schema = self.schemas.get(self.channels[channel_id].schema_id)
        return schema.name if schema is not None else ''

    def _select(self, topics):
        by_topic = {}
        for cid, channel in self.channels.items():
            by_topic.setdefault(channel.topic, cid)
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
        channel = self.channels[channel_id]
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
            try:
                msg = deserialize_message(data, classes[channel_id])
            except Exception:  # noqa: BLE001 - rclpy raises bare RuntimeErrors here
                self.contents.undecodable += 1
                continue
            yield BagMessage(self.channels[channel_id].topic, self._type_name(channel_id),
                             log_time, msg)


def _parse_qos(text):
    if not text:
        return []
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return profiles if isinstance(profiles, list) else []


def open_bag(path, keep_messages=True):
    """Scan path and return a Bag; raises BagError if it is not a readable MCAP file."""
    return Bag(path, keep_messages)


def read_messages(path, topics=None):
    """(topic, msg_type, log_time_ns, msg) for the file's messages in log-time order."""
    return open_bag(path).messages(topics)
