"""Recover a bag whose writer died (SIGKILL, power loss) before ``close()``.

Such a bag's ``<name>_0.mcap`` has no summary, indexes or footer, and may end in the middle
of a record; ``metadata.yaml`` is missing. :func:`recover` reads the file front to back with
the mcap ``StreamReader`` and keeps every schema, channel, message and metadata record up
to the first truncated or corrupt record (a chunk is kept whole or not at all). It writes
them into a fresh, complete and indexed MCAP file and writes ``metadata.yaml``.

Files: the rebuilt file is written as ``<name>_0.mcap.recovering`` and renamed over
``<name>_0.mcap`` (atomic), after the original has been kept as
``<name>_0.mcap.incomplete`` (a hard link, or a copy where links are not possible). So the
directory always holds a readable ``<name>_0.mcap``, and a failed recovery can be re-run.

A bag that is already complete (footer and summary present) is left unchanged; only a
missing ``metadata.yaml`` is written for it.

``main(argv)`` is the ``clutch-sim recover DIR`` command line front-end.
"""

from __future__ import annotations

import io
import os
import shutil
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import zstandard
from mcap.exceptions import InvalidMagic, McapError
from mcap.reader import make_reader
from mcap.records import Channel, DataEnd, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary
from mcap.writer import MCAP0_MAGIC

from clutch_sim.bag.bag_file import McapBagFile
from clutch_sim.bag.errors import BagError
from clutch_sim.bag.layout import INCOMPLETE_SUFFIX, RECOVERING_SUFFIX, find_mcap_file
from clutch_sim.bag.metadata import (
    METADATA_FILE_NAME,
    ROSBAG2_MCAP_METADATA_NAME,
    BagSummary,
    TopicCount,
    parse_qos_profiles_yaml,
    write_metadata_yaml,
)

_CORRUPT_DATA_ERRORS = (
    McapError,
    EOFError,  # from _ExactReader: the file ends inside a record
    ValueError,  # includes CRC mismatches and bad UTF-8
    struct.error,
    zstandard.ZstdError,
    RuntimeError,  # what lz4.frame raises for a damaged frame
)
"""What reading a truncated or corrupt MCAP file raises."""

ReadProgress = Callable[[int, int], None]
"""Called with (bytes read, file size) as a file is read front to back."""


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover` kept."""

    bag_dir: Path
    messages_per_topic: dict[str, int]
    """Messages kept per topic name, in channel order."""
    already_complete: bool
    """True when the MCAP file was complete and has been left unchanged."""
    incomplete_copy: Path | None
    """Where the original, truncated file was kept; None when it was complete."""

    @property
    def total_messages(self) -> int:
        """Number of messages kept over all topics."""
        return sum(self.messages_per_topic.values())

    def describe(self) -> str:
        """One line for the command line, e.g. ``recovered 3 messages (/a: 3) into DIR``."""
        topics = ", ".join(f"{name}: {n}" for name, n in self.messages_per_topic.items())
        line = (f"recovered {self.total_messages} messages ({topics or 'no topics'}) "
                f"into {self.bag_dir}")
        if self.already_complete:
            line += " (the bag was already complete and was left unchanged)"
        return line


def recover(bag_dir: str | os.PathLike, progress: ReadProgress | None = None) -> RecoveryReport:
    """Make the bag in ``bag_dir`` complete and readable again; see the module docstring.
    ``progress`` follows the reading of a file that is rebuilt (a complete one is not read).

    :raises BagError: when ``bag_dir`` or its MCAP file is missing, the file is not an
        MCAP file, or the new files cannot be written.
    """
    bag_dir = Path(os.path.abspath(bag_dir))
    if not bag_dir.is_dir():
        raise BagError(f"bag directory {bag_dir} does not exist")
    source = find_mcap_file(bag_dir)
    try:
        summary = _complete_summary(source)
        if summary is not None:
            return _report_complete(bag_dir, source, summary)
        return _rebuild(bag_dir, source, progress)
    except OSError as error:
        raise BagError(f"cannot recover {source}: {error.strerror or error}") from None


def _complete_summary(path: Path) -> Summary | None:
    """Return the summary of a complete MCAP file (ends in footer and magic), else None."""
    with open(path, "rb") as stream:
        if os.fstat(stream.fileno()).st_size < 2 * len(MCAP0_MAGIC):
            return None
        stream.seek(-len(MCAP0_MAGIC), io.SEEK_END)
        if stream.read() != MCAP0_MAGIC:
            return None
        stream.seek(0)
        try:
            return make_reader(stream).get_summary()
        except _CORRUPT_DATA_ERRORS:
            return None


def _report_complete(bag_dir: Path, source: Path, summary: Summary) -> RecoveryReport:
    """Report a complete file's counts; write ``metadata.yaml`` only if it is missing."""
    bag_summary = _bag_summary_from_mcap(source.name, summary)
    if not (bag_dir / METADATA_FILE_NAME).exists():
        write_metadata_yaml(bag_dir, bag_summary)
    counts = {topic.name: topic.message_count for topic in bag_summary.topics}
    return RecoveryReport(bag_dir, counts, already_complete=True, incomplete_copy=None)


def _bag_summary_from_mcap(file_name: str, summary: Summary) -> BagSummary:
    """Build the metadata.yaml summary from an MCAP summary section."""
    statistics = summary.statistics
    counts = statistics.channel_message_counts if statistics else {}
    topics = []
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        if schema is not None:
            topics.append(_topic_count(channel, schema.name, counts.get(channel.id, 0)))
    if statistics is None or statistics.message_count == 0:
        return BagSummary(file_name, topics, None, None)
    return BagSummary(file_name, topics, statistics.message_start_time, statistics.message_end_time)


def _topic_count(channel: Channel, type_name: str, message_count: int) -> TopicCount:
    """Return the metadata of one channel written by :class:`~clutch_sim.bag.writer.BagWriter`."""
    return TopicCount(
        name=channel.topic,
        type_name=type_name,
        qos_profiles=parse_qos_profiles_yaml(channel.metadata.get("offered_qos_profiles", "")),
        message_count=message_count,
        type_description_hash=channel.metadata.get("topic_type_hash", ""),
    )


def _rebuild(bag_dir: Path, source: Path, progress: ReadProgress | None) -> RecoveryReport:
    """Copy the readable records of ``source`` into a new complete file that replaces it."""
    rebuilt_path = source.with_name(source.name + RECOVERING_SUFFIX)
    rebuilt = McapBagFile(rebuilt_path, "zstd", file_name=source.name)
    try:
        _copy_readable_records(source, rebuilt, progress)
    except BaseException:
        rebuilt.abandon()
        rebuilt_path.unlink(missing_ok=True)
        raise
    bag_summary = rebuilt.finish()
    backup = source.with_name(source.name + INCOMPLETE_SUFFIX)
    _keep_original(source, backup)
    os.replace(rebuilt_path, source)
    write_metadata_yaml(bag_dir, bag_summary)
    counts = {topic.name: topic.message_count for topic in bag_summary.topics}
    return RecoveryReport(bag_dir, counts, already_complete=False, incomplete_copy=backup)


def _copy_readable_records(source: Path, rebuilt: McapBagFile,
                           progress: ReadProgress | None) -> None:
    """Write the schemas, channels, messages and metadata of ``source`` into ``rebuilt``.

    rosbag2's own metadata record is not copied; ``rebuilt.finish()`` writes a new one.
    """
    schemas: dict[int, Schema] = {}
    channel_ids: dict[int, int] = {}
    for record in _readable_records(source, progress):
        _copy_record(record, schemas, channel_ids, rebuilt)


def _readable_records(source: Path, progress: ReadProgress | None) -> Iterator[McapRecord]:
    """Yield the data-section records of ``source`` up to the first truncated or corrupt one.

    Records inside a chunk come out only when the whole chunk decoded and passed its CRC.
    """
    with open(source, "rb") as raw:
        size = os.fstat(raw.fileno()).st_size
        reader = StreamReader(_ExactReader(raw, size, progress), validate_crcs=True,
                              record_size_limit=size)
        records = reader.records  # one generator: the property makes a new one on each access
        while True:  # not a for loop: the errors to stop at come out of next()
            try:
                record = next(records)
            except StopIteration:
                return
            except InvalidMagic:
                raise BagError(f"{source} is not an MCAP file") from None
            except _CORRUPT_DATA_ERRORS:
                return
            if isinstance(record, (DataEnd, Footer)):
                return
            yield record


def _copy_record(
    record: object, schemas: dict[int, Schema], channel_ids: dict[int, int], rebuilt: McapBagFile
) -> None:
    """Copy one record; ``schemas`` and ``channel_ids`` (old id -> new id) track the state."""
    if isinstance(record, Message):
        new_id = channel_ids.get(record.channel_id)
        if new_id is not None:
            rebuilt.write(new_id, record.data, record.log_time, record.publish_time)
    elif isinstance(record, Schema):
        schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        schema = schemas.get(record.schema_id)
        if record.id not in channel_ids and schema is not None:
            topic = _topic_count(record, schema.name, 0)
            channel_ids[record.id] = rebuilt.add_topic(
                topic.name,
                topic.type_name,
                schema.data.decode("utf-8"),
                topic.qos_profiles,
                topic.type_description_hash,
            )
    elif isinstance(record, Metadata) and record.name != ROSBAG2_MCAP_METADATA_NAME:
        rebuilt.add_metadata(record.name, record.metadata)


def _keep_original(source: Path, backup: Path) -> None:
    """Keep ``source`` as ``backup`` (hard link, or copy), replacing an older backup."""
    backup.unlink(missing_ok=True)
    try:
        os.link(source, backup)
    except OSError:
        shutil.copy2(source, backup)


class _ExactReader:
    """A binary file wrapper whose ``read(n)`` returns exactly n bytes or raises EOFError.

    The mcap StreamReader accepts short reads at the end of a file, so a record cut off by
    a crash could otherwise be decoded from partial bytes.
    """

    def __init__(self, raw: io.BufferedReader, size: int, progress: ReadProgress | None):
        """Wrap ``raw`` (``size`` bytes), which must be positioned at the start of the file."""
        self._raw = raw
        self._size = size
        self._progress = progress
        self._read = 0  # bytes

    def read(self, size: int) -> bytes:
        """Return exactly ``size`` bytes."""
        data = self._raw.read(size)
        if len(data) != size:
            raise EOFError(f"file ends {size - len(data)} bytes before the end of a record")
        self._read += size
        if self._progress is not None:
            self._progress(self._read, self._size)
        return data
