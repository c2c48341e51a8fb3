"""
Recover a recording whose writer was killed: a complete, indexed copy of what survived.

An MCAP file cut off by a hard kill (or a full disk) has no summary and no
footer, so indexed readers (rosbags, the mcap indexed reader, Foxglove)
refuse it.  `recover(IN, OUT)` reads IN up to its last complete record, as
`bag.reader` does, and writes OUT with every schema, channel, message
(log and publish times, sequence numbers) and metadata record found, then
the rosbag2 metadata, the summary and the footer, as `mcap recover` and
`ros2 bag reindex` do.  The records in a chunk the writer had not finished
are lost; the report says how many bytes that was.
"""
from __future__ import annotations

from dataclasses import dataclass
import os

from flexbeam_sim.bag.reader import _CutOff
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import iter_records
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.writer import CUSTOM_METADATA_NAME
from flexbeam_sim.bag.writer import rosbag2_metadata
from flexbeam_sim.bag.writer import ROSBAG2_METADATA_NAME
from flexbeam_sim.bag.writer import rosbag2_record
from flexbeam_sim.bag.writer import TopicSummary
from mcap.records import Channel
from mcap.records import DataEnd
from mcap.records import Header
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import Schema
from mcap.writer import CompressionType
from mcap.writer import LIBRARY_IDENTIFIER
from mcap.writer import Writer
import yaml


@dataclass
class Recovery:
    """What recover() found in IN and wrote to OUT."""

    source: str
    target: str
    was_cut_off: bool
    bytes_kept: int
    file_size: int
    messages: int = 0
    topics: int = 0
    metadata_records: int = 0
    start_time_ns: int | None = None
    end_time_ns: int | None = None

    def describe(self) -> str:
        span = ('no messages' if not self.messages else
                f'{self.messages} messages on {self.topics} topics from '
                f'{self.start_time_ns * 1e-9:.3f} s to {self.end_time_ns * 1e-9:.3f} s')
        if self.was_cut_off:
            head = (f'recovered {span} and {self.metadata_records} metadata records from the '
                    f'first {self.bytes_kept} of {self.file_size} bytes of {self.source}; '
                    f'the last {self.file_size - self.bytes_kept} bytes (an unfinished record) '
                    f'are lost')
        else:
            head = f'{self.source} was complete: copied {span}'
        return f'{head}; wrote {self.target} (indexed, with summary)'


def recover(source, target) -> Recovery:
    """Write `target`, a complete indexed copy of what `source` holds; BagError if unreadable."""
    source, target = os.fspath(source), os.fspath(target)
    contents = open_bag(source).contents       # validates the file and finds the cut
    if os.path.exists(target) and os.path.samefile(source, target):
        raise BagError(f'recover writes a new file: {target} is the recording itself')
    try:
        out = open(target, 'xb')
    except FileExistsError:
        raise BagError(f'cannot write {target}: the file exists (delete it, or choose '
                       f'another name)') from None
    except OSError as err:
        raise BagError(f'cannot write {target}: {err.strerror or err}') from None
    result = Recovery(source, target, contents.truncated, contents.bytes_read,
                      contents.file_size)
    try:
        with out, open(source, 'rb') as stream:
            _copy(_intact_records(stream, contents), out, result, os.path.basename(target))
    except BaseException:
        os.unlink(target)
        raise
    return result


def _intact_records(stream, contents):
    """Every record that reads, damaged pieces skipped, up to a cut (reader.iter_records)."""
    records = []
    try:
        for found, _ in iter_records(stream, contents.file_size, not contents.truncated,
                                     lambda at, why: None):
            records.extend(found)
    except _CutOff:
        pass
    # declarations first: with a damaged chunk they may survive only in the summary
    declared = [r for r in records if isinstance(r, (Header, Schema, Channel))]
    data = []
    for record in records:
        if isinstance(record, DataEnd):
            break
        if not isinstance(record, (Header, Schema, Channel)):
            data.append(record)
    seen = set()
    for record in declared:
        key = (type(record).__name__, getattr(record, 'id', None))
        if key not in seen:
            seen.add(key)
            yield record
    yield from data


def _copy(records, out, result, file_name):
    writer = Writer(out, compression=CompressionType.NONE)
    schemas, channels, counts, times = {}, {}, {}, []
    channel_records = {}
    custom = {}
    started = False
    for record in records:
        if isinstance(record, Header):
            writer.start(profile=record.profile,
                         library=f'flexbeam_sim recover; {LIBRARY_IDENTIFIER}')
            started = True
        elif isinstance(record, Schema):
            schemas[record.id] = (record, writer.register_schema(
                name=record.name, encoding=record.encoding, data=record.data))
        elif isinstance(record, Channel):
            new_schema = schemas[record.schema_id][1] if record.schema_id in schemas else 0
            channels[record.id] = writer.register_channel(
                topic=record.topic, message_encoding=record.message_encoding,
                schema_id=new_schema, metadata=dict(record.metadata))
            channel_records[record.id] = record
        elif isinstance(record, Message):
            if record.channel_id not in channels:
                continue                     # its declaration was in a damaged piece
            writer.add_message(channel_id=channels[record.channel_id],
                               log_time=record.log_time, data=record.data,
                               publish_time=record.publish_time, sequence=record.sequence)
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            times.append(record.log_time)
        elif isinstance(record, Metadata) and record.name != ROSBAG2_METADATA_NAME:
            writer.add_metadata(record.name, dict(record.metadata))
            result.metadata_records += 1
            if record.name == CUSTOM_METADATA_NAME:
                custom = dict(record.metadata)
    if not started:
        raise BagError(f'{result.source} has no MCAP header record')
    topics = []
    for cid, channel in channel_records.items():
        schema = schemas.get(channel.schema_id, (None,))[0]
        qos = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]') or [{}]
        topics.append(TopicSummary(channel.topic, schema.name if schema else '', qos[0],
                                   channel.metadata.get('topic_type_hash', ''),
                                   counts.get(cid, 0)))
    first, last = (min(times), max(times)) if times else (None, None)
    writer.add_metadata(ROSBAG2_METADATA_NAME, rosbag2_record(
        rosbag2_metadata(file_name, topics, first, last, custom)))
    writer.finish()
    result.messages, result.topics = len(times), len(channel_records)
    result.start_time_ns, result.end_time_ns = first, last
