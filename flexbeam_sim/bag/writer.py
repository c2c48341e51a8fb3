"""
Write MCAP recordings laid out the way rosbag2 writes them.

The file is what `ros2 bag record -s mcap` produces: profile ``ros2``, one
``ros2msg`` schema per type holding the full concatenated definition, ``cdr``
messages, per-channel ``offered_qos_profiles`` and a ``rosbag2`` metadata
record written on close. rosbag2, Foxglove and the ``rosbags`` library read it.

Messages go into uncompressed chunks that are flushed to the file when they
reach ``chunk_size`` bytes or are ``flush_interval`` seconds old, so a writer
killed with SIGKILL leaves a file readable up to its last complete chunk
(see ``bag_reader``).
"""

from dataclasses import dataclass
import importlib
import json
import os
from pathlib import Path
import re
import sys
import threading
import time

from mcap.writer import CompressionType
from mcap.writer import LIBRARY_IDENTIFIER
from mcap.writer import Writer
from rclpy.serialization import serialize_message
from rosidl_parser.definition import AbstractNestedType
from rosidl_parser.definition import AbstractSequence
from rosidl_parser.definition import AbstractString
from rosidl_parser.definition import AbstractWString
from rosidl_parser.definition import BasicType
from rosidl_parser.definition import NamespacedType
import yaml


class RecordingError(ValueError):
    """The recording cannot be created or written."""


ROSBAG2_METADATA_VERSION = 9  # Jazzy's BagMetadata version
ROSBAG2_METADATA_NAME = 'rosbag2'
CUSTOM_METADATA_NAME = 'flexbeam_sim'   # the recorder's own metadata, written at once

# What a DDS publisher reports for "unspecified" durations, as rosbag2 records it.
_INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}


@dataclass(frozen=True)
class Channel:
    """Handle for a topic added to a recording."""

    topic: str
    msg_type: str          # e.g. 'sensor_msgs/msg/JointState'
    msg_class: type
    channel_id: int


# --------------------------------------------------------------------------
# Message types and their definitions

def message_type_name(msg_class):
    """'sensor_msgs/msg/JointState' for sensor_msgs.msg.JointState."""
    module = getattr(msg_class, '__module__', '') or ''
    parts = module.split('.')
    if not (isinstance(msg_class, type) and hasattr(msg_class, 'SLOT_TYPES')
            and len(parts) >= 2 and parts[1] == 'msg'):
        raise RecordingError(
            f'{msg_class!r} is not a ROS message class (expected e.g. std_msgs.msg.Float64)')
    return f'{parts[0]}/msg/{msg_class.__name__}'


def _share_dirs(package):
    """Candidate share/<package> directories, the ament index first (as rosbag2 does)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        yield Path(get_package_share_directory(package))
    except Exception:  # no AMENT_PREFIX_PATH (plain venv) or package not indexed
        pass
    # Installed layouts put share/ next to lib/: /opt/ros/jazzy, colcon install/<pkg>, a venv.
    try:
        module = importlib.import_module(package)
        module_dir = Path(next(iter(module.__path__))).resolve()
    except (ImportError, StopIteration, AttributeError):
        module_dir = None
    if module_dir is not None:
        for parent in module_dir.parents:
            yield parent / 'share' / package
    yield Path(sys.prefix) / 'share' / package


def _interface_text(package, kind, name):
    for share in _share_dirs(package):
        candidate = share / kind / f'{name}.msg'
        if candidate.is_file():
            return candidate.read_text(encoding='utf-8')
    raise RecordingError(f'no definition file {package}/{kind}/{name}.msg found')


def _interface_json(package, kind, name):
    for share in _share_dirs(package):
        candidate = share / kind / f'{name}.json'
        if candidate.is_file():
            return json.loads(candidate.read_text(encoding='utf-8'))
    return None


# Same rules as rosbag2_cpp's LocalMessageDefinitionSource, so the schema text
# is byte-for-byte what `ros2 bag record` would store.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'}
_DELIMITER = '=' * 80 + '\n'


def _split_type(type_name):
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise RecordingError(f'message type name {type_name!r} not understood')


def full_message_definition(type_name):
    """Return the .msg text of a type followed by all its dependencies, as rosbag2 stores it."""
    seen = set()

    def append(name, depth):
        if depth <= 0:
            raise RecordingError(f'definition of {type_name} nests too deeply')
        package, kind, short = _split_type(name)
        text = _interface_text(package, kind, short)
        deps = set()
        for match in _FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVES:
                continue
            deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                text += '\n' + _DELIMITER + f'MSG: {dep}\n' + append(dep, depth - 1)
        return text

    return append(type_name, 50)


def type_description_hash(type_name):
    """RIHS01 hash that Jazzy stores as 'topic_type_hash', or '' if not installed."""
    package, kind, short = _split_type(type_name)
    description = _interface_json(package, kind, short)
    for entry in (description or {}).get('type_hashes', []):
        if entry.get('type_name') == type_name:
            return entry.get('hash_string', '')
    return ''


# --------------------------------------------------------------------------
# CDR length
#
# rclpy's serialize_message returns rmw_fastrtps' *estimated* size, which adds
# alignment padding after every empty sequence of 2/4/8-byte elements
# (Fast-CDR's size calculator aligns for the first element even when there is
# none). The encoded data is correct but followed by up to 4 garbage bytes per
# empty sequence; rosbags rejects more than 3 trailing bytes. We compute the
# true CDR length from the message and cut the buffer there.

_BASIC_SIZES = {
    'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1,
    'int16': 2, 'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4,
    'int64': 8, 'uint64': 8, 'double': 8,
}


def _basic_size(basic_type):
    try:
        return _BASIC_SIZES[basic_type.typename]
    except KeyError:
        raise RecordingError(f'CDR size of {basic_type.typename} not supported') from None


def _align(offset, size, gaps=None):
    aligned = offset + (-offset % size)
    if gaps is not None and aligned > offset:
        gaps.append((offset, aligned))
    return aligned


def _field_end(field_type, value, offset, gaps=None):
    if isinstance(field_type, BasicType):
        size = _basic_size(field_type)
        return _align(offset, size, gaps) + size
    if isinstance(field_type, AbstractWString):
        raise RecordingError('wstring fields are not supported')
    if isinstance(field_type, AbstractString):
        return _align(offset, 4, gaps) + 4 + len(value.encode('utf-8')) + 1
    if isinstance(field_type, NamespacedType):
        return _message_end(value, offset, gaps)
    if isinstance(field_type, AbstractNestedType):
        if isinstance(field_type, AbstractSequence):
            offset = _align(offset, 4, gaps) + 4
        element_type = field_type.value_type
        if isinstance(element_type, BasicType):
            count = len(value)
            if count == 0:  # no padding without an element: this is what rmw over-counts
                return offset
            size = _basic_size(element_type)
            return _align(offset, size, gaps) + count * size
        for element in value:
            offset = _field_end(element_type, element, offset, gaps)
        return offset
    raise RecordingError(f'unknown field type {field_type!r}')


def _message_end(msg, offset, gaps=None):
    slot_types = type(msg).SLOT_TYPES
    if not slot_types:  # empty .msg: generators add one uint8 placeholder
        return offset + 1
    for name, field_type in zip(msg.get_fields_and_field_types(), slot_types):
        offset = _field_end(field_type, getattr(msg, name), offset, gaps)
    return offset


def _can_overshoot(msg_class, _seen=None):
    """Tell whether the type holds a sequence of multi-byte primitives (anywhere)."""
    seen = _seen if _seen is not None else set()
    for field_type in msg_class.SLOT_TYPES:
        while isinstance(field_type, AbstractNestedType):
            if (isinstance(field_type, AbstractSequence)
                    and isinstance(field_type.value_type, BasicType)
                    and _basic_size(field_type.value_type) > 1):
                return True
            field_type = field_type.value_type
        if isinstance(field_type, NamespacedType):
            key = '/'.join(field_type.namespaced_name())
            if key not in seen:
                seen.add(key)
                module = importlib.import_module('.'.join(field_type.namespaces))
                if _can_overshoot(getattr(module, field_type.name), seen):
                    return True
    return False


def cdr_length(msg):
    """Exact length of msg in CDR, including the 4-byte encapsulation header."""
    return 4 + _message_end(msg, 0)


def serialize_exact(msg, check_tail=True):
    """
    Return serialize_message() cut to the message's true CDR length, padding zeroed.

    Fast-CDR leaves the alignment padding as it found the buffer, so two
    serializations of one message could differ there; zeroed, a recording
    of a deterministic run is the same file every time.
    """
    data = serialize_message(msg)
    if not check_tail:
        return data
    gaps = []
    length = 4 + _message_end(msg, 0, gaps)
    if length > len(data):
        raise RecordingError(
            f'{type(msg).__name__}: computed CDR length {length} exceeds the '
            f'{len(data)} bytes rclpy produced; refusing to write a damaged message')
    if not gaps:
        return data[:length]
    out = bytearray(data[:length])
    for start, end in gaps:
        out[4 + start:4 + end] = bytes(end - start)
    return bytes(out)


# --------------------------------------------------------------------------
# QoS, as rosbag2 (metadata version 9) serialises rclcpp::QoS

_DDS_REPORTED_DEFAULTS = {  # what an RMW reports for SYSTEM_DEFAULT policies
    'history': 'keep_last', 'reliability': 'reliable',
    'durability': 'volatile', 'liveliness': 'automatic',
}


def _policy(kind, value):
    name = value.name.lower()
    return _DDS_REPORTED_DEFAULTS[kind] if name == 'system_default' else name


def _duration(duration):
    nanoseconds = duration.nanoseconds
    if nanoseconds <= 0:  # unspecified: the publisher offers "infinite"
        return dict(_INFINITE_DURATION)
    return {'sec': nanoseconds // 10**9, 'nsec': nanoseconds % 10**9}


def qos_profile_dict(qos):
    """Give an offered profile (an rclpy QoSProfile, read field by field) as rosbag2 writes it."""
    return {
        'history': _policy('history', qos.history),
        'depth': int(qos.depth),
        'reliability': _policy('reliability', qos.reliability),
        'durability': _policy('durability', qos.durability),
        'deadline': _duration(qos.deadline),
        'lifespan': _duration(qos.lifespan),
        'liveliness': _policy('liveliness', qos.liveliness),
        'liveliness_lease_duration': _duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


# what rclpy's QoSProfile(depth=10), a publisher's default, offers
DEFAULT_QOS = {
    'history': 'keep_last', 'depth': 10, 'reliability': 'reliable', 'durability': 'volatile',
    'deadline': _INFINITE_DURATION, 'lifespan': _INFINITE_DURATION, 'liveliness': 'automatic',
    'liveliness_lease_duration': _INFINITE_DURATION, 'avoid_ros_namespace_conventions': False,
}


def _yaml(data):
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


# --------------------------------------------------------------------------

@dataclass
class _TopicStats:
    channel: Channel
    qos: dict
    type_hash: str
    count: int = 0


class McapRecorder:
    """
    One MCAP file being written. Not a global: the owner creates and closes it.

    ``metadata`` (str -> str) is written at once as a metadata record named
    'flexbeam_sim' (so it survives a hard kill) and repeated as ``custom_data``
    in the rosbag2 metadata written on close.

    A chunk's age is checked in write(); an owner whose topics can go quiet
    calls flush() from a timer. The owner must close() (also on SIGTERM):
    without it the open chunk and the summary are missing, though every
    chunk flushed before stays readable with bag_reader.
    """

    def __init__(self, path, *, chunk_size=256 * 1024, flush_interval=1.0,
                 metadata=None, overwrite=False, clock=time.monotonic):
        self.path = os.fspath(path)
        self._clock = clock     # wall s, for a chunk's age; tests pass one they move
        if not self.path:
            raise RecordingError('recording path is empty')
        self._chunk_size = int(chunk_size)
        self._flush_interval = float(flush_interval)
        self._custom_data = _string_dict('metadata', metadata or {})
        try:
            self._file = open(self.path, 'wb' if overwrite else 'xb')
        except FileExistsError:
            raise RecordingError(
                f'cannot record to {self.path}: the file exists (delete it, or record to '
                f'another file)'
            ) from None
        except OSError as err:
            raise RecordingError(
                f'cannot record to {self.path}: {err.strerror or err}') from err
        # Chunk boundaries are ours (size and age); the library's own limit is never reached.
        self._writer = Writer(self._file, chunk_size=2**62,
                              compression=CompressionType.NONE)
        self._lock = threading.Lock()
        self._topics = {}
        self._schema_ids = {}
        self._check_tail = {}
        self._chunk_bytes = 0
        self._chunk_started = None
        self._message_count = 0
        self._first_time = None
        self._last_time = None
        self._closed = False
        try:
            self._guard(self._writer.start, profile='ros2',
                        library=f'flexbeam_sim recorder; {LIBRARY_IDENTIFIER}')
            if self._custom_data:
                self._guard(self._writer.add_metadata, CUSTOM_METADATA_NAME, self._custom_data)
            self._guard(self._writer.flush)  # a full disk shows now, not mid-run
        except BaseException:
            self._file.close()
            raise

    # -- public API ---------------------------------------------------------

    def add_topic(self, topic, msg_type, qos=None):
        """Register a topic (fully qualified name, e.g. publisher.topic_name)."""
        type_name = message_type_name(msg_type)
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.channel.msg_class is not msg_type:
                    raise RecordingError(
                        f'topic {topic} already recorded as {known.channel.msg_type}, '
                        f'not {type_name}')
                return known.channel
            schema_id = self._schema_ids.get(type_name)
            if schema_id is None:
                definition = full_message_definition(type_name)
                schema_id = self._guard(self._writer.register_schema, name=type_name,
                                        encoding='ros2msg', data=definition.encode('utf-8'))
                self._schema_ids[type_name] = schema_id
                self._check_tail[msg_type] = _can_overshoot(msg_type)
            qos_dict = qos_profile_dict(qos) if qos is not None else \
                {k: dict(v) if isinstance(v, dict) else v for k, v in DEFAULT_QOS.items()}
            type_hash = type_description_hash(type_name)
            channel_id = self._guard(
                self._writer.register_channel, topic=topic, message_encoding='cdr',
                schema_id=schema_id,
                metadata={'offered_qos_profiles': _yaml([qos_dict]),
                          'topic_type_hash': type_hash})
            channel = Channel(topic, type_name, msg_type, channel_id)
            self._topics[topic] = _TopicStats(channel, qos_dict, type_hash)
            return channel

    def write(self, topic, msg, log_time_ns, publish_time_ns=None):
        """
        Append one message; topic is a name or the Channel from add_topic.

        msg is a message of the topic's type, or its CDR bytes exactly as
        published (what the `sim` node's encoders make).
        """
        name = topic.topic if isinstance(topic, Channel) else topic
        with self._lock:
            self._check_open()
            stats = self._topics.get(name)
            if stats is None:
                raise RecordingError(f'topic {name} was not added to {self.path}')
            msg_class = stats.channel.msg_class
            if isinstance(msg, bytes):
                data = msg
            elif type(msg) is msg_class:
                data = serialize_exact(msg, self._check_tail[msg_class])
            else:
                raise RecordingError(
                    f'topic {name} records {stats.channel.msg_type}, got {type(msg).__name__}')
            log_time = int(log_time_ns)
            publish_time = log_time if publish_time_ns is None else int(publish_time_ns)
            if log_time < 0 or publish_time < 0:
                raise RecordingError(f'negative timestamp on {name}: {log_time}')
            stats.count += 1
            self._guard(self._writer.add_message, channel_id=stats.channel.channel_id,
                        log_time=log_time, data=data, publish_time=publish_time,
                        sequence=stats.count)
            self._message_count += 1
            self._first_time = log_time if self._first_time is None else min(
                self._first_time, log_time)
            self._last_time = log_time if self._last_time is None else max(
                self._last_time, log_time)
            now = self._clock()
            if self._chunk_started is None:
                self._chunk_started = now
            self._chunk_bytes += len(data) + 31  # + message record header
            if (self._chunk_bytes >= self._chunk_size
                    or now - self._chunk_started >= self._flush_interval):
                self._flush_locked()

    def write_metadata(self, name, data):
        """
        Add a metadata record, e.g. ('parameters', {'time_step': '0.001'}).

        Written to the file at once (closing the current chunk), so it survives a kill.
        """
        if name == ROSBAG2_METADATA_NAME:
            raise RecordingError("metadata name 'rosbag2' is reserved for rosbag2's own record")
        record = _string_dict(f'metadata {name!r}', data)
        with self._lock:
            self._check_open()
            self._guard(self._writer.add_metadata, str(name), record)
            self._flush_locked()

    def flush(self):
        """Close the current chunk and hand everything to the OS."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def close(self):
        """Write the rosbag2 metadata and the summary. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.add_metadata(ROSBAG2_METADATA_NAME,
                                          rosbag2_record(self._bag_metadata()))
                self._writer.finish()
                self._file.flush()
            except OSError as err:
                raise RecordingError(f'finishing {self.path} failed: {err}') from err
            finally:
                self._file.close()

    def abandon(self):
        """
        Stop after a write failed (a full disk): close the file as it is, no summary.

        What reached the disk stays a cut-off recording that the reader and
        `replay --recover` read up to its last complete record.
        """
        with self._lock:
            self._closed = True
            try:
                self._file.close()
            except OSError:
                pass      # the buffered tail cannot be written either

    @property
    def closed(self):
        return self._closed

    @property
    def message_count(self):
        return self._message_count

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    # -- internals ----------------------------------------------------------

    def _check_open(self):
        if self._closed:
            raise RecordingError(f'recording {self.path} is closed')

    def _guard(self, operation, *args, **kwargs):
        try:
            return operation(*args, **kwargs)
        except OSError as err:
            raise RecordingError(f'writing {self.path} failed: {err}') from err

    def _flush_locked(self):
        self._guard(self._writer.flush)
        self._chunk_bytes = 0
        self._chunk_started = None

    def _bag_metadata(self):
        topics = [TopicSummary(stats.channel.topic, stats.channel.msg_type, stats.qos,
                               stats.type_hash, stats.count) for stats in self._topics.values()]
        return rosbag2_metadata(os.path.basename(self.path), topics, self._first_time,
                                self._last_time, self._custom_data)


@dataclass(frozen=True)
class TopicSummary:
    """One topic's line in the rosbag2 metadata."""

    name: str
    msg_type: str
    qos: dict          # offered QoS profile as rosbag2 records it
    type_hash: str
    count: int


def rosbag2_record(bag_metadata):
    """Build the 'rosbag2' metadata record as rosbag2's MCAP storage writes it."""
    return {'serialized_metadata': _yaml(bag_metadata), 'ROS_DISTRO': _ros_distro()}


def rosbag2_metadata(file_name, topics, first_time, last_time, custom_data):
    """Build the 'rosbag2' metadata record's content (BagMetadata) for one MCAP file."""
    count = sum(t.count for t in topics)
    start = first_time or 0
    duration = (last_time - start) if count else 0
    return {
        'version': ROSBAG2_METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name,
                'type': t.msg_type,
                'serialization_format': 'cdr',
                'offered_qos_profiles': [t.qos],
                'type_description_hash': t.type_hash,
             },
             'message_count': t.count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': count,
        }],
        'custom_data': dict(custom_data),
        'ros_distro': _ros_distro(),
    }


def _ros_distro():
    return os.environ.get('ROS_DISTRO') or 'jazzy'


def _string_dict(what, data):
    # MCAP metadata is str -> str; converting silently would hide caller bugs.
    for key, value in data.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise RecordingError(
                f'{what}: keys and values must be str, got {key!r}: {value!r}')
    return dict(data)
