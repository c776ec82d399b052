"""A minimal writer of chunked, indexed MCAP files (https://mcap.dev/spec, major version 0).

It writes only what a rosbag2 bag needs, in this layout::

    Magic Header
    data section: Schema, Channel and Metadata records as they are added;
                  Chunk records of Message records, each followed by its Message Index records;
                  Data End
    summary:      Schemas, Channels, Statistics, Chunk Indexes, Metadata Indexes
                  Summary Offsets (one per non-empty group)
    Footer Magic

Every CRC is filled in: each chunk's CRC32 of its uncompressed records, the data section CRC
(computed once, by :meth:`ChunkedMcapWriter.finish` reading the file back, so that writing a
chunk does not pay for it) and the summary CRC. Integers are little-endian,
times are uint64 nanoseconds, offsets and lengths are in bytes from the start of the file.

Speed: :meth:`ChunkedMcapWriter.write` appends one message record to an in-memory chunk and
its (log time, offset) to the channel's message index. Every COMPRESS_BLOCK_SIZE bytes the
pending records are compressed into the chunk's compressed stream, so the work is spread
evenly over the writes: finishing a chunk only ends the stream and writes it out, which keeps
a real-time writer's pauses short. The chunk's time range is kept as messages arrive;
counting and index records are done once per chunk.
"""

from __future__ import annotations

import struct
import sys
import zlib
from array import array
from collections.abc import Callable, Iterable
from pathlib import Path

import zstandard

MAGIC = b"\x89MCAP0\r\n"
"""Magic bytes at the start and the end of an MCAP file."""

CHUNK_SIZE = 768 * 1024
"""Default size limit of a chunk's uncompressed records, in bytes (rosbag2's default)."""

COMPRESS_BLOCK_SIZE = 16 * 1024
"""Bytes of pending records compressed at once (about 40 us of zstd): compressing
a whole 1 MiB chunk at its end took up to 3 ms, a lost period or more of a 1 kHz loop."""

ZSTD_LEVEL = 1
"""zstd compression level of the chunks: the ``Default`` level of the MCAP C++ writer that
rosbag2 uses. Level 3 gives ~8 % smaller recorded bags but takes 1.5-2 x as long."""

_OP_HEADER = 0x01
_OP_FOOTER = 0x02
_OP_SCHEMA = 0x03
_OP_CHANNEL = 0x04
_OP_MESSAGE = 0x05
_OP_CHUNK = 0x06
_OP_MESSAGE_INDEX = 0x07
_OP_CHUNK_INDEX = 0x08
_OP_STATISTICS = 0x0B
_OP_METADATA = 0x0C
_OP_METADATA_INDEX = 0x0D
_OP_SUMMARY_OFFSET = 0x0E
_OP_DATA_END = 0x0F

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_RECORD_PREFIX = struct.Struct("<BQ")
"""Opcode and content length (bytes) that start every record."""
_MESSAGE_PREFIX = struct.Struct("<BQHIQQ")
"""Record prefix, channel id, sequence, log time and publish time of a Message record."""
_MESSAGE_FIELDS_SIZE = _MESSAGE_PREFIX.size - _RECORD_PREFIX.size
"""Bytes of a Message record's content before its data."""
_CHUNK_FIELDS = struct.Struct("<QQQI")
"""Message start and end time, uncompressed size and uncompressed CRC of a Chunk record."""
_CHUNK_INDEX_FIELDS = struct.Struct("<QQQQ")
"""Message start and end time, chunk start offset and chunk length of a Chunk Index record."""
_STATISTICS_FIELDS = struct.Struct("<QHIIIIQQ")
_SUMMARY_OFFSET_FIELDS = struct.Struct("<BQQ")
_FOOTER_PREFIX = struct.Struct("<BQQQ")
"""Record prefix, summary start and summary offset start: what the summary CRC ends with."""
_FOOTER_CONTENT_SIZE = 8 + 8 + 4

_pack_message_prefix = _MESSAGE_PREFIX.pack
_NO_TIME_RANGE = (1 << 64, -1)
"""Smallest and largest log time (ns) of no message: any message's time narrows it."""


class ChunkedMcapWriter:
    """Writes one MCAP file whose messages go into compressed, indexed chunks.

    Not thread-safe. After an exception in a write the file may end in an incomplete record,
    which readers and :func:`clutch_sim.bag.recover.recover` treat as a truncated file.
    """

    def __init__(
        self,
        path: Path,
        *,
        profile: str,
        library: str,
        compression: str,
        chunk_size: int = CHUNK_SIZE,
    ) -> None:
        """Create ``path`` (truncating it) and write the magic and the Header record.

        :param profile: the Header's profile, e.g. ``"ros2"``.
        :param library: the Header's name and version of the writing software.
        :param compression: chunk compression: ``"zstd"``, ``"lz4"`` or ``""`` (none).
        :param chunk_size: a chunk is finished once its uncompressed records reach this
            many bytes.
        :raises OSError: when the file cannot be created.
        :raises ValueError: for an unknown compression.
        """
        self._new_compressor = _compressor_factory(compression)
        self._compression = compression
        self._chunk_size = chunk_size
        # The file stays open until finish() or abandon(), so no context manager here.
        self._path = path
        self._stream = open(path, "wb")
        self._offset = 0
        """File offset of the next byte written, in bytes."""
        self.chunks_finished = 0
        """Chunks written so far (by size or by a flush)."""
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        """Encoded records for the summary section, in file order."""
        self._records = bytearray()
        """Records of the open chunk not compressed yet."""
        self._chunk_compressor = self._new_compressor()
        self._compressed = bytearray()
        """The open chunk's compressed records so far."""
        self._chunk_uncompressed_size = 0
        """Bytes of the open chunk's records already fed to the compressor."""
        self._chunk_crc = 0
        """CRC32 of those records."""
        self._message_indexes: dict[int, array[int]] = {}
        """Per channel id: log time (ns) and chunk offset (bytes) of each message in the open
        chunk, as uint64 ``time0, offset0, time1, offset1, ...``: the Message Index entries."""
        self._chunk_message_counts: dict[int, int] = {}
        """Per channel id: messages in finished chunks."""
        self._chunk_time_range: tuple[int, int] | None = None
        """Smallest and largest log time (ns) in finished chunks."""
        self._open_time_range = _NO_TIME_RANGE
        """Smallest and largest log time (ns) in the open chunk, kept as messages arrive:
        finding them in the message indexes took over 0.1 ms per chunk."""
        self._write(MAGIC + _record(_OP_HEADER, _string(profile) + _string(library)))

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; return its id (1, 2, ...)."""
        schema_id = len(self._schemas) + 1
        content = _U16.pack(schema_id) + _string(name) + _string(encoding) + _u32_bytes(data)
        self._schemas.append(_record(_OP_SCHEMA, content))
        self._write(self._schemas[-1])
        return schema_id

    def add_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """Write a Channel record; return its id (1, 2, ...) for :meth:`write`."""
        channel_id = len(self._channels) + 1
        content = (
            _U16.pack(channel_id)
            + _U16.pack(schema_id)
            + _string(topic)
            + _string(message_encoding)
            + _string_map(metadata)
        )
        self._channels.append(_record(_OP_CHANNEL, content))
        self._write(self._channels[-1])
        self._message_indexes[channel_id] = array("Q")
        self._chunk_message_counts[channel_id] = 0
        return channel_id

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Add one message (times in nanoseconds) to the open chunk; see :meth:`write_batch`."""
        self.write_batch(((channel_id, data, log_time_ns, publish_time_ns),))

    def write_batch(self, messages: Iterable[tuple[int, bytes, int, int]]) -> None:
        """Add ``(channel_id, data, log_time_ns, publish_time_ns)`` messages to the open chunk,
        in order: one call per batch saves a real-time writer about a quarter of the cost.

        Finishes the chunk once it holds ``chunk_size`` bytes. Every ``channel_id`` must come
        from :meth:`add_channel` (else KeyError).
        """
        indexes, pack = self._message_indexes, _pack_message_prefix
        records, fed_size = self._records, self._chunk_uncompressed_size
        start_ns, end_ns = self._open_time_range
        try:
            for channel_id, data, log_time_ns, publish_time_ns in messages:
                # Comparisons, not min() and max(): two calls fewer per message.
                if log_time_ns < start_ns:
                    start_ns = log_time_ns
                if log_time_ns > end_ns:
                    end_ns = log_time_ns
                index = indexes[channel_id]
                index.append(log_time_ns)
                index.append(fed_size + len(records))
                # sequence 0: rosbag2 does not record one
                records += pack(_OP_MESSAGE, _MESSAGE_FIELDS_SIZE + len(data), channel_id, 0,
                                log_time_ns, publish_time_ns)
                records += data
                if fed_size + len(records) >= self._chunk_size:
                    self._open_time_range = (start_ns, end_ns)
                    self._finish_chunk()
                    start_ns, end_ns = self._open_time_range  # the new chunk's
                elif len(records) >= COMPRESS_BLOCK_SIZE:
                    self._compress_pending()
                else:
                    continue
                records, fed_size = self._records, self._chunk_uncompressed_size
        finally:
            self._open_time_range = (start_ns, end_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a Metadata record ``name`` (outside any chunk) and index it."""
        record = _record(_OP_METADATA, _string(name) + _string_map(data))
        index = _U64.pack(self._offset) + _U64.pack(len(record)) + _string(name)
        self._metadata_indexes.append(_record(_OP_METADATA_INDEX, index))
        self._write(record)

    def flush(self) -> None:
        """Finish the open chunk (if it holds a message) and flush the file to the OS."""
        self._finish_chunk()
        self._stream.flush()

    def message_counts(self) -> dict[int, int]:
        """Messages written so far per channel id, the open chunk included."""
        return {
            channel_id: count + len(self._message_indexes[channel_id]) // 2
            for channel_id, count in self._chunk_message_counts.items()
        }

    def log_time_range(self) -> tuple[int, int] | None:
        """Smallest and largest log time (ns) written so far, or None without messages."""
        start_ns, end_ns = self._open_time_range
        open_range = None if end_ns < start_ns else (start_ns, end_ns)
        return _union(self._chunk_time_range, open_range)

    def finish(self) -> None:
        """Finish the open chunk; write Data End, the summary and the footer; close the file."""
        self._finish_chunk()
        self._stream.flush()
        self._write(_record(_OP_DATA_END, _U32.pack(_file_crc(self._path, self._offset))))
        summary_start = self._offset
        summary, summary_offset_start = self._summary_section(summary_start)
        footer_prefix = _FOOTER_PREFIX.pack(
            _OP_FOOTER, _FOOTER_CONTENT_SIZE, summary_start, summary_offset_start
        )
        summary_crc = zlib.crc32(footer_prefix, zlib.crc32(summary))
        self._stream.write(summary + footer_prefix + _U32.pack(summary_crc) + MAGIC)
        self._stream.close()

    def abandon(self) -> None:
        """Close the file without finishing it; the open chunk is lost."""
        self._stream.close()

    def _write(self, data: bytes | bytearray | array[int]) -> None:
        """Append ``data`` to the data section, keeping its offset up to date."""
        self._stream.write(data)
        self._offset += memoryview(data).nbytes

    def _compress_pending(self) -> None:
        """Move the pending records into the open chunk's compressed stream."""
        records = self._records
        self._chunk_crc = zlib.crc32(records, self._chunk_crc)
        self._chunk_uncompressed_size += len(records)
        self._compressed += self._chunk_compressor.compress(records)
        self._records = bytearray()

    def _finish_chunk(self) -> None:
        """Write the open chunk and its Message Index records, if it holds a message."""
        if not self._records and not self._chunk_uncompressed_size:
            return
        self._compress_pending()
        compressed = self._compressed
        compressed += self._chunk_compressor.finish()
        indexes = [(cid, index) for cid, index in self._message_indexes.items() if index]
        start_ns, end_ns = self._open_time_range
        chunk_start = self._offset
        uncompressed_size = self._chunk_uncompressed_size
        self._write(_chunk_prefix(start_ns, end_ns, uncompressed_size, self._chunk_crc,
                                  self._compression, len(compressed)))
        self._write(compressed)
        index_start = self._offset
        index_offsets = {}
        for channel_id, index in indexes:
            index_offsets[channel_id] = self._offset
            for part in _message_index(channel_id, index):
                self._write(part)
            self._chunk_message_counts[channel_id] += len(index) // 2
            self._message_indexes[channel_id] = array("Q")
        self._chunk_indexes.append(
            _chunk_index(
                start_ns=start_ns,
                end_ns=end_ns,
                chunk_start=chunk_start,
                chunk_length=index_start - chunk_start,
                message_index_offsets=index_offsets,
                message_index_length=self._offset - index_start,
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=uncompressed_size,
            )
        )
        self._chunk_time_range = _union(self._chunk_time_range, (start_ns, end_ns))
        self._open_time_range = _NO_TIME_RANGE
        self.chunks_finished += 1
        self._chunk_compressor = self._new_compressor()
        self._compressed = bytearray()
        self._chunk_uncompressed_size = self._chunk_crc = 0

    def _statistics(self) -> bytes:
        """Return the Statistics record of the file as written so far."""
        counts = {cid: count for cid, count in self._chunk_message_counts.items() if count}
        start_ns, end_ns = self._chunk_time_range or (0, 0)
        fields = _STATISTICS_FIELDS.pack(
            sum(counts.values()),
            len(self._schemas),
            len(self._channels),
            0,  # attachments
            len(self._metadata_indexes),
            len(self._chunk_indexes),
            start_ns,
            end_ns,
        )
        return _record(_OP_STATISTICS, fields + _u16_u64_map(counts))

    def _summary_section(self, summary_start: int) -> tuple[bytearray, int]:
        """Return the summary section and the summary offset section after it, and the file
        offset (bytes) where the latter starts; ``summary_start`` is where the former starts.
        """
        groups = (
            (_OP_SCHEMA, self._schemas),
            (_OP_CHANNEL, self._channels),
            (_OP_STATISTICS, [self._statistics()]),
            (_OP_CHUNK_INDEX, self._chunk_indexes),
            (_OP_METADATA_INDEX, self._metadata_indexes),
        )
        data = bytearray()
        offsets = bytearray()
        for opcode, records in groups:
            if records:
                group = b"".join(records)
                fields = _SUMMARY_OFFSET_FIELDS.pack(opcode, summary_start + len(data), len(group))
                offsets += _record(_OP_SUMMARY_OFFSET, fields)
                data += group
        return data + offsets, summary_start + len(data)


class _ZstdStream:
    """One zstd frame: each compress() call ends a block, so its output is complete."""

    _context = zstandard.ZstdCompressor(level=ZSTD_LEVEL)

    def __init__(self) -> None:
        self._stream = self._context.compressobj()

    def compress(self, data: bytes | bytearray) -> bytes:
        return self._stream.compress(data) + self._stream.flush(
            zstandard.COMPRESSOBJ_FLUSH_BLOCK)

    def finish(self) -> bytes:
        return self._stream.flush(zstandard.COMPRESSOBJ_FLUSH_FINISH)


class _Lz4Stream:
    """One lz4 frame, its header given with the first output."""

    def __init__(self) -> None:
        import lz4.frame  # imported only when used: lz4 is an optional dependency

        self._stream = lz4.frame.LZ4FrameCompressor(auto_flush=True)
        self._header = self._stream.begin()

    def compress(self, data: bytes | bytearray) -> bytes:
        output, self._header = self._header + self._stream.compress(data), b""
        return output

    def finish(self) -> bytes:
        output, self._header = self._header + self._stream.flush(), b""
        return output


class _Uncompressed:
    """Chunk compression ``""``: the records as they are."""

    def compress(self, data: bytes | bytearray) -> bytes | bytearray:
        return data  # no copy: the writer appends it to the chunk and drops its own buffer

    def finish(self) -> bytes:
        return b""


_ChunkStream = _ZstdStream | _Lz4Stream | _Uncompressed


def _compressor_factory(compression: str) -> Callable[[], _ChunkStream]:
    """Return what makes one chunk's compressed stream for ``compression``."""
    streams = {"zstd": _ZstdStream, "lz4": _Lz4Stream, "": _Uncompressed}
    if compression not in streams:
        raise ValueError(f"unknown MCAP chunk compression {compression!r}")
    return streams[compression]


def _file_crc(path: Path, size: int) -> int:
    """CRC32 of the first ``size`` bytes of the file at ``path``, read in 1 MiB blocks."""
    crc = 0
    with open(path, "rb") as stream:
        while size > 0:
            block = stream.read(min(size, 1 << 20))
            if not block:
                raise OSError(f"{path} ends {size} bytes early")
            crc, size = zlib.crc32(block, crc), size - len(block)
    return crc


def _union(a: tuple[int, int] | None, b: tuple[int, int] | None) -> tuple[int, int] | None:
    """The smallest time range (ns) covering both ranges; None stands for an empty range."""
    if a is None or b is None:
        return a or b
    return min(a[0], b[0]), max(a[1], b[1])


def _record(opcode: int, content: bytes) -> bytes:
    """Return a record: opcode, content length (bytes), content."""
    return _RECORD_PREFIX.pack(opcode, len(content)) + content


def _string(text: str) -> bytes:
    """Serialise an MCAP String: uint32 byte length and UTF-8 bytes."""
    return _u32_bytes(text.encode("utf-8"))


def _u32_bytes(data: bytes) -> bytes:
    """Serialise uint32-length-prefixed bytes."""
    return _U32.pack(len(data)) + data


def _string_map(mapping: dict[str, str]) -> bytes:
    """Serialise a ``Map<string, string>``: uint32 byte length, then key, value, ..."""
    return _u32_bytes(b"".join(_string(key) + _string(value) for key, value in mapping.items()))


def _u16_u64_map(mapping: dict[int, int]) -> bytes:
    """Serialise a ``Map<uint16, uint64>``: uint32 byte length, then key, value, ..."""
    entries = [number for item in mapping.items() for number in item]
    return _u32_bytes(struct.pack("<" + "HQ" * len(mapping), *entries))


def _chunk_prefix(
    start_ns: int,
    end_ns: int,
    uncompressed_size: int,
    uncompressed_crc: int,
    compression: str,
    compressed_size: int,
) -> bytes:
    """Return a Chunk record up to its compressed records, which follow it in the file.

    :param uncompressed_size: length of the records before compression, in bytes
        (``uncompressed_crc``: their CRC32; ``compressed_size``: length after).
    """
    fields = (
        _CHUNK_FIELDS.pack(start_ns, end_ns, uncompressed_size, uncompressed_crc)
        + _string(compression)
        + _U64.pack(compressed_size)
    )
    return _RECORD_PREFIX.pack(_OP_CHUNK, len(fields) + compressed_size) + fields


def _message_index(channel_id: int, index: array[int]) -> tuple[bytes, array[int]]:
    """Return a Message Index record for ``log time ns, offset, ...`` uint64 entries as its
    fields and its entries, to be written one after the other: copying the entries (16 bytes
    per message of the chunk) into one record would cost more than writing them."""
    if sys.byteorder == "big":
        index = array("Q", index)
        index.byteswap()
    entries_size = index.itemsize * len(index)
    fields = _U16.pack(channel_id) + _U32.pack(entries_size)
    return _RECORD_PREFIX.pack(_OP_MESSAGE_INDEX, len(fields) + entries_size) + fields, index


def _chunk_index(
    *,
    start_ns: int,
    end_ns: int,
    chunk_start: int,
    chunk_length: int,
    message_index_offsets: dict[int, int],
    message_index_length: int,
    compression: str,
    compressed_size: int,
    uncompressed_size: int,
) -> bytes:
    """Return a Chunk Index record.

    :param start_ns: smallest log time in the chunk, in nanoseconds (``end_ns``: largest).
    :param chunk_start: file offset of the Chunk record, in bytes.
    :param chunk_length: length of the whole Chunk record, in bytes.
    :param message_index_offsets: file offset (bytes) of each channel's Message Index record.
    :param message_index_length: length of all the chunk's Message Index records, in bytes.
    :param compressed_size: length of the chunk's compressed records, in bytes
        (``uncompressed_size``: before compression).
    """
    content = (
        _CHUNK_INDEX_FIELDS.pack(start_ns, end_ns, chunk_start, chunk_length)
        + _u16_u64_map(message_index_offsets)
        + _U64.pack(message_index_length)
        + _string(compression)
        + _U64.pack(compressed_size)
        + _U64.pack(uncompressed_size)
    )
    return _record(_OP_CHUNK_INDEX, content)
