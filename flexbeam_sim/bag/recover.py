"""
Recover a recording whose writer was killed: a complete, indexed copy of what survived.

An MCAP file cut off by a hard kill (or a full disk) has no summary and no
footer, so indexed readers (rosbags, the mcap indexed reader, Foxglove)
refuse it.  `recover(IN, OUT)` reads IN up to its last complete record, as
`bag.reader` does (damaged pieces skipped), and writes OUT with every schema,
channel, message (log and publish times, sequence numbers), metadata record
and attachment found, then the rosbag2 metadata, the summary and the footer,
as `mcap recover` and `ros2 bag reindex` do.  The records in a chunk the
writer had not finished are lost; the report says how many bytes that was.

IN is read twice, streamed: a first pass finds the declarations and the cut
(keeping counts, not messages), a second copies record by record, so the
memory used does not grow with the file.  IN must be a regular file (a FIFO
or a device is refused before a byte is read).  A write that fails (a full
disk) removes OUT and raises BagError saying why.
"""
from __future__ import annotations

from dataclasses import dataclass
import os

from flexbeam_sim.bag.reader import _CutOff
from flexbeam_sim.bag.reader import BagError
from flexbeam_sim.bag.reader import iter_records
from flexbeam_sim.bag.reader import open_bag
from flexbeam_sim.bag.reader import open_regular
from flexbeam_sim.bag.writer import CUSTOM_METADATA_NAME
from flexbeam_sim.bag.writer import rosbag2_metadata
from flexbeam_sim.bag.writer import ROSBAG2_METADATA_NAME
from flexbeam_sim.bag.writer import rosbag2_record
from flexbeam_sim.bag.writer import TopicSummary
from mcap.records import Attachment
from mcap.records import DataEnd
from mcap.records import Message
from mcap.records import Metadata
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
    damaged_pieces: int = 0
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
        elif self.damaged_pieces:
            head = (f'recovered {span} and {self.metadata_records} metadata records from '
                    f'{self.source}')
        else:
            head = f'{self.source} was complete: copied {span}'
        if self.damaged_pieces:
            head += f'; {self.damaged_pieces} damaged piece(s) skipped'
        return f'{head}; wrote {self.target} (indexed, with summary)'


def recover(source, target) -> Recovery:
    """Write `target`, a complete indexed copy of what `source` holds; BagError if unreadable."""
    source, target = os.fspath(source), os.fspath(target)
    scan = open_bag(source, keep_messages=False)    # validates the file and finds the cut
    contents = scan.contents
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
                      contents.file_size, damaged_pieces=len(contents.damage))
    try:
        with out, open_regular(source) as stream:
            _copy(scan, _data_records(stream, contents), out, result, os.path.basename(target))
    except OSError as err:
        _remove(target)
        raise BagError(f'cannot write {target}: {err.strerror or err}; nothing was kept '
                       f'(the partial copy is removed)') from None
    except BaseException:
        _remove(target)
        raise
    return result


def _remove(path):
    try:
        os.unlink(path)
    except OSError:
        pass


def _data_records(stream, contents):
    """Yield the data section's messages, metadata and attachments, damage skipped."""
    try:
        for found, _ in iter_records(stream, contents.file_size, not contents.truncated,
                                     lambda at, why: None):
            for record in found:
                if isinstance(record, DataEnd):
                    return
                if isinstance(record, (Message, Metadata, Attachment)):
                    yield record
    except _CutOff:
        pass


def _copy(scan, records, out, result, file_name):
    writer = Writer(out, compression=CompressionType.NONE)
    profile = scan.contents.profile or ('ros2' if any(
        c.message_encoding == 'cdr' for c in scan.channels.values()) else '')
    writer.start(profile=profile, library=f'flexbeam_sim recover; {LIBRARY_IDENTIFIER}')
    schemas = {sid: writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
               for sid, s in sorted(scan.schemas.items())}
    channels = {cid: writer.register_channel(
        topic=c.topic, message_encoding=c.message_encoding,
        schema_id=schemas.get(c.schema_id, 0), metadata=dict(c.metadata))
        for cid, c in sorted(scan.channels.items())}
    counts, first, last = {}, None, None
    custom = {}
    for record in records:
        if isinstance(record, Message):
            if record.channel_id not in channels:
                continue                     # its declaration was in a damaged piece
            writer.add_message(channel_id=channels[record.channel_id],
                               log_time=record.log_time, data=record.data,
                               publish_time=record.publish_time, sequence=record.sequence)
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            first = record.log_time if first is None else min(first, record.log_time)
            last = record.log_time if last is None else max(last, record.log_time)
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name,
                                  record.media_type, record.data)
        elif record.name != ROSBAG2_METADATA_NAME:
            writer.add_metadata(record.name, dict(record.metadata))
            result.metadata_records += 1
            if record.name == CUSTOM_METADATA_NAME:
                custom = dict(record.metadata)
    topics = []
    for cid, channel in sorted(scan.channels.items()):
        schema = scan.schemas.get(channel.schema_id)
        topics.append(TopicSummary(channel.topic, schema.name if schema else '',
                                   _first_qos(channel.metadata.get('offered_qos_profiles', '')),
                                   channel.metadata.get('topic_type_hash', ''),
                                   counts.get(cid, 0)))
    writer.add_metadata(ROSBAG2_METADATA_NAME, rosbag2_record(
        rosbag2_metadata(file_name, topics, first, last, custom)))
    writer.finish()
    result.messages, result.topics = sum(counts.values()), len(channels)
    result.start_time_ns, result.end_time_ns = first, last


def _first_qos(text):
    try:
        profiles = yaml.safe_load(text or '[]')
    except yaml.YAMLError:
        return {}
    return profiles[0] if isinstance(profiles, list) and profiles and isinstance(
        profiles[0], dict) else {}
