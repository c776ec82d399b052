"""Write rosbag2 (Jazzy, MCAP storage) bag directories from CDR-serialised messages.

A bag directory ``DIR`` holds ``DIR/<basename(DIR)>_0.mcap`` and ``DIR/metadata.yaml``.
The MCAP file uses the ``ros2`` profile, ``ros2msg`` schemas, ``cdr`` channels carrying
rosbag2's ``offered_qos_profiles`` / ``topic_type_hash`` channel metadata, zstd (or lz4, or
uncompressed) chunks of at most about 1 MiB, message and chunk indexes, a statistics record
and all CRCs. The records are written by :mod:`clutch_sim.bag.mcap_records` (its cost per
message: ``bench/bag_write.py``); the ``mcap`` package is only used for reading.

Crash safety: the open chunk lives in memory until it is finished. ``BagWriter.write``
finishes it and flushes the file whenever ``flush_interval_s`` of wall-clock time has
passed since the last flush (checked with ``time.monotonic()`` on every write), so after a
process kill every message written more than ``flush_interval_s`` before the last write is
in complete chunks on disk and :func:`clutch_sim.bag.recover.recover` gets it back. If
writes may pause, call :meth:`BagWriter.flush` from a timer as well.

Threading and signals: a BagWriter is not thread-safe and takes no locks. Use it from one
thread (the main thread). ``close()`` may be called from a Python signal handler (which runs
on the main thread, possibly in the middle of ``write()``): it notices an interrupted write,
then keeps only the chunks already on disk and rebuilds the file as ``recover()`` does.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from time import monotonic
from types import TracebackType
from typing import TYPE_CHECKING

from clutch_sim.bag.bag_file import COMPRESSION, McapBagFile
from clutch_sim.bag.errors import BagError
from clutch_sim.bag.layout import is_bag_file, mcap_file_name
from clutch_sim.bag.metadata import write_metadata_yaml
from clutch_sim.bag.recover import recover

if TYPE_CHECKING:
    from typing import Self

_TYPE_NAME = re.compile(r"[A-Za-z0-9_]+/(?:msg|srv|action)/[A-Za-z0-9_]+")

_OPEN = "open"
_BUSY = "busy"
"""A write, flush or registration is in progress, or one failed part-way."""
_CLOSED = "closed"


class BagWriter:
    """Writes one rosbag2 bag directory (MCAP storage, Jazzy metadata version 9)."""

    def __init__(
        self,
        bag_dir: str | os.PathLike,
        *,
        overwrite: bool = False,
        compression: str = "zstd",
        flush_interval_s: float = 0.5,
    ) -> None:
        """Create ``bag_dir`` and start ``bag_dir/<basename>_0.mcap``.

        :param bag_dir: bag directory to create; its parent must exist and be writable.
        :param overwrite: replace an existing bag directory (only one that holds nothing
            but bag files: ``metadata.yaml`` and ``*.mcap*``).
        :param compression: MCAP chunk compression, ``"zstd"``, ``"lz4"`` or ``"none"``.
        :param flush_interval_s: wall-clock seconds between chunk flushes to disk; this is
            the most data a process kill can lose (keep it below 1 s).
        :raises BagError: when the directory exists (without ``overwrite``) or cannot be
            created, or an argument is invalid.
        """
        if compression not in COMPRESSION:
            raise BagError(f"unknown compression {compression!r} for bag {bag_dir}")
        if not flush_interval_s > 0:
            raise BagError(f"flush_interval_s must be > 0 for bag {bag_dir}")
        self.bag_dir = Path(os.path.abspath(bag_dir))
        _create_bag_directory(self.bag_dir, overwrite)
        mcap_path = self.bag_dir / mcap_file_name(self.bag_dir)
        try:
            self._file = McapBagFile(mcap_path, compression, file_name=mcap_path.name)
        except OSError as error:
            raise BagError(f"cannot create {mcap_path}: {error.strerror}") from None
        self._channel_ids: set[int] = set()
        """Ids returned by add_topic; checked by write without a method call."""
        self._flush_interval_s = flush_interval_s
        self._next_flush_s = monotonic() + flush_interval_s
        self._state = _OPEN

    @property
    def mcap_path(self) -> Path:
        """Path of the MCAP file being written."""
        return self._file.path

    def add_topic(
        self,
        name: str,
        type_name: str,
        schema_text: str,
        qos_profiles: list[dict],
        type_description_hash: str = "",
    ) -> int:
        """Add a topic and return its channel id for :meth:`write`.

        :param name: topic name, e.g. ``/clutch/torque``; each topic once.
        :param type_name: message type, e.g. ``std_msgs/msg/Float64``.
        :param schema_text: full ``ros2msg`` definition (see ``msg_adapters.messages.definitions``).
        :param qos_profiles: offered QoS profiles, e.g. ``[qos_profile()]``.
        :param type_description_hash: optional ``RIHS01_...`` hash of the type.
        :raises BagError: for a duplicate topic, a malformed type name or a closed bag.
        """
        self._check_open()
        if not _TYPE_NAME.fullmatch(type_name):
            raise BagError(
                f"type {type_name!r} of topic {name} is not 'pkg/msg/Name' ({self.bag_dir})"
            )
        if name in self._file.topic_names:
            raise BagError(f"topic {name} was already added to bag {self.bag_dir}")
        self._state = _BUSY
        channel_id = self._file.add_topic(
            name, type_name, schema_text, qos_profiles, type_description_hash
        )
        self._channel_ids.add(channel_id)
        self._state = _OPEN
        return channel_id

    def write(
        self,
        channel_id: int,
        cdr_bytes: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Write one CDR-serialised message.

        :param channel_id: id returned by :meth:`add_topic`.
        :param cdr_bytes: the message serialised as CDR (with its encapsulation header).
        :param log_time_ns: log time in nanoseconds (the simulated time of the message).
        :param publish_time_ns: publish time in nanoseconds; defaults to ``log_time_ns``.
        :raises BagError: for an unknown channel, a negative time, or a closed bag.
        """
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
        self.write_batch([(channel_id, cdr_bytes, log_time_ns, publish_time_ns)])

    def write_batch(self, messages: list[tuple[int, bytes, int, int]]) -> None:
        """Write ``(channel_id, cdr_bytes, log_time_ns, publish_time_ns)`` messages: the same
        as :meth:`write` for each, with the checks of the bag state and of the flush deadline
        done once for the batch.

        :raises BagError: as :meth:`write`, before any message of the batch is written.
        """
        if self._state is not _OPEN:
            self._check_open()
        for channel_id, _, log_time_ns, publish_time_ns in messages:
            if log_time_ns < 0 or publish_time_ns < 0 or channel_id not in self._channel_ids:
                raise BagError(
                    f"invalid message for bag {self.bag_dir}: channel {channel_id}, "
                    f"log time {log_time_ns} ns, publish time {publish_time_ns} ns"
                )
        self._state = _BUSY
        self._file.write_batch(messages)
        now_s = monotonic()
        if now_s >= self._next_flush_s:
            self._flush_chunk(now_s)
        self._state = _OPEN

    @property
    def chunks_finished(self) -> int:
        """Chunks finished so far (by size or by a flush)."""
        return self._file.chunks_finished

    def flush(self) -> None:
        """Finish the open chunk and hand it to the OS now (e.g. from a timer while idle)."""
        self._check_open()
        self._state = _BUSY
        self._flush_chunk(monotonic())
        self._state = _OPEN

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP Metadata record ``name`` with string keys and values."""
        self._check_open()
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
            raise BagError(f"metadata {name!r} for bag {self.bag_dir} must map str to str")
        self._state = _BUSY
        self._file.add_metadata(name, data)
        self._state = _OPEN

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes) and write ``metadata.yaml``. Idempotent.

        If a write was interrupted (a signal handler calling close) or failed part-way,
        the open chunk is dropped and the file is rebuilt from the chunks already on disk
        (the original is kept as ``*.mcap.incomplete``).

        :raises BagError: when the files cannot be written.
        """
        state, self._state = self._state, _CLOSED
        if state is _CLOSED:
            return
        if state is _BUSY:
            self._salvage()
            return
        try:
            summary = self._file.finish()
            write_metadata_yaml(self.bag_dir, summary)
        except OSError as error:
            raise BagError(f"cannot finish bag {self.bag_dir}: {error.strerror}") from None

    def __enter__(self) -> Self:
        """Return self; the bag is closed when the block ends."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Close the bag, also when the block raised."""
        self.close()

    def _flush_chunk(self, now_s: float) -> None:
        """Finish the open chunk, flush the file and schedule the next flush after ``now_s``."""
        self._file.flush()
        self._next_flush_s = now_s + self._flush_interval_s

    def _check_open(self) -> None:
        """Raise BagError unless the writer accepts calls."""
        if self._state is _CLOSED:
            raise BagError(f"bag {self.bag_dir} is closed")
        if self._state is _BUSY:
            raise BagError(
                f"an earlier call on bag {self.bag_dir} failed or was interrupted part-way; "
                "close() it to keep the data flushed so far"
            )

    def _salvage(self) -> None:
        """Close after an interrupted write: keep the complete chunks on disk, rebuild indexes."""
        try:
            self._file.abandon()
        except OSError:
            pass  # the bytes that reached the OS are all recover needs
        recover(self.bag_dir)


def _create_bag_directory(bag_dir: Path, overwrite: bool) -> None:
    """Create the empty bag directory, removing an old bag first if ``overwrite``."""
    if bag_dir.exists() or bag_dir.is_symlink():
        if not overwrite:
            raise BagError(
                f"bag directory {bag_dir} already exists; pass overwrite to replace it "
                "(clutch-sim: --overwrite, the node: -p record.overwrite:=true)"
            )
        _remove_old_bag(bag_dir)
    if not bag_dir.parent.is_dir():
        raise BagError(
            f"cannot create bag directory {bag_dir}: {bag_dir.parent} is not a directory"
        )
    try:
        bag_dir.mkdir()
    except OSError as error:
        raise BagError(f"cannot create bag directory {bag_dir}: {error.strerror}") from None


def _remove_old_bag(bag_dir: Path) -> None:
    """Delete ``bag_dir`` if it holds nothing but bag files, else raise BagError."""
    if bag_dir.is_symlink() or not bag_dir.is_dir():
        raise BagError(f"cannot overwrite {bag_dir}: it is not a directory")
    foreign = sorted(p.name for p in bag_dir.iterdir() if not is_bag_file(p))
    if foreign:
        examples = ", ".join(foreign[:3])
        raise BagError(
            f"refusing to overwrite {bag_dir}: it holds files that are not bag files ({examples})"
        )
    try:
        shutil.rmtree(bag_dir)
    except OSError as error:
        raise BagError(f"cannot remove old bag directory {bag_dir}: {error.strerror}") from None
