"""Reading a bag chunk by chunk, with memory bounded by a few chunks whatever its length.

The summary section (the mcap library reads it) lists every chunk with its time range and
the file offsets of its Message Index records. Chunks are read in order of their first log
time: each is decompressed once, and its messages per topic are located from its message
indexes as arrays (no per-message Python work), or by walking its records where a writer
left the indexes out. Messages are handed on in batches, each batch holding every message
with a log time before the next chunk's first: chunks whose time ranges overlap (another
writer's chunking or order) are merged correctly, at the cost of holding the overlap.

Message records inside a chunk (https://mcap.dev/spec): opcode (1 byte), record length
(uint64), channel id (uint16), sequence (uint32), log time and publish time (uint64, ns),
then the message's CDR bytes.
"""

import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import lz4.frame
import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from clutch_sim.bag.errors import BagError
from clutch_sim.bag.layout import find_mcap_file
from clutch_sim.bag.mcap_records import (  # the records' layouts, as the writer has them
    _CHUNK_FIELDS,
    _FOOTER_CONTENT_SIZE,
    _MESSAGE_FIELDS_SIZE,
    _MESSAGE_PREFIX,
    _OP_MESSAGE,
    _OP_MESSAGE_INDEX,
    _RECORD_PREFIX,
    MAGIC,
)

_MESSAGE_DATA_START = _MESSAGE_PREFIX.size
"""Bytes from a Message record's opcode to its data."""
_ORDER_SHIFT = 32
"""A message's file order is (its chunk's place in the file << 32) + its offset in the
chunk: chunks are read in time order, which another writer's file order need not be."""
BATCH_MESSAGES = 200_000
"""Messages gathered before a batch is handed on: per-batch array work is amortised over
many ticks, and a batch of our recordings stays near 10 MB."""
WINDOW_BYTES = 4 << 20
"""Bytes of an unchunked data section read at a time."""
_ALL_TIME = 1 << 64


class TopicMessages:
    """One topic's messages of a batch, in log-time order (ties in file order).

    ``rows`` is a (messages, bytes) uint8 array when they all have the same length (the
    fixed-layout state messages), else None and ``payloads`` lists the bytes of each.
    """

    def __init__(self, log_time_ns: np.ndarray, order: np.ndarray,
                 rows: np.ndarray | None, payloads: list[bytes] | None):
        self.log_time_ns = log_time_ns
        self.order = order
        self.rows = rows
        self._payloads = payloads

    def __len__(self) -> int:
        return len(self.log_time_ns)

    @property
    def payloads(self) -> list[bytes]:
        if self._payloads is None:
            self._payloads = [row.tobytes() for row in self.rows]
        return self._payloads


class _Piece:
    """A topic's messages from one chunk not yet handed on: times, file order, and where
    their data lie in the chunk's decompressed bytes."""

    def __init__(self, chunk: np.ndarray, log_time_ns: np.ndarray, order: np.ndarray,
                 start: np.ndarray, length: np.ndarray):
        sort = np.lexsort((order, log_time_ns))  # a writer may index them out of order
        self.chunk = chunk
        self.log_time_ns, self.order = log_time_ns[sort], order[sort]
        self.start, self.length = start[sort], length[sort]

    def split(self, horizon_ns: int) -> "_Piece | None":
        """Keep the messages before `horizon_ns`; return the rest (None if none)."""
        cut = int(np.searchsorted(self.log_time_ns, horizon_ns, side="left"))
        if cut == len(self.log_time_ns):
            return None
        rest = _Piece.__new__(_Piece)
        rest.chunk = self.chunk
        for name in ("log_time_ns", "order", "start", "length"):
            whole = getattr(self, name)
            setattr(rest, name, whole[cut:])
            setattr(self, name, whole[:cut])
        return rest

    def rows(self, width: int) -> np.ndarray:
        return _rows_at(self.chunk, self.start, width)

    def payloads(self) -> list[bytes]:
        data = self.chunk.data
        return [bytes(data[s:s + n]) for s, n in zip(self.start.tolist(),
                                                     self.length.tolist(), strict=True)]


@dataclass(frozen=True)
class _Channel:
    topic: str
    type_name: str
    schema: object  # mcap.records.Schema, None for a schemaless channel


class BagStream:
    """An MCAP bag read chunk by chunk from its summary."""

    def __init__(self, bag_dir: str | Path):
        self.bag_dir = Path(bag_dir)
        self.path = find_mcap_file(bag_dir)
        try:
            with open(self.path, "rb") as stream:
                reader = make_reader(stream)
                summary = reader.get_summary()
                if summary is None:
                    raise McapError("it has no summary section")
                self.metadata = {record.name: dict(record.metadata)
                                 for record in reader.iter_metadata()}
        except (McapError, struct.error, EOFError, ValueError) as error:
            raise BagError(f"bag {bag_dir}: cannot read {self.path.name} ({error}); if the "
                           f"recording was killed, run 'clutch-sim recover {bag_dir}'") from None
        self._channels = {
            channel.id: _Channel(channel.topic, schema.name if schema else "", schema)
            for channel in sorted(summary.channels.values(), key=lambda c: c.id)
            for schema in [summary.schemas.get(channel.schema_id)]}
        self.topics = {c.topic: c.type_name for c in self._channels.values()}
        self._decoders: dict[str, object] = {}
        statistics = summary.statistics
        counts = statistics.channel_message_counts if statistics else {}
        self.message_counts: dict[str, int] = {}  # a topic may have several channels
        for cid, channel in self._channels.items():
            self.message_counts[channel.topic] = (self.message_counts.get(channel.topic, 0)
                                                  + counts.get(cid, 0))
        self.start_ns = statistics.message_start_time if statistics else 0
        self.end_ns = statistics.message_end_time if statistics else 0
        self._chunks = sorted(summary.chunk_indexes,
                              key=lambda c: (c.message_start_time, c.chunk_start_offset))
        # Messages outside chunks (a writer without chunking) are read from the data section.
        self._unchunked = not self._chunks and bool(statistics and statistics.message_count)

    def decode(self, topic: str, payload: bytes):
        """One message of `topic` decoded from its CDR bytes (attributes as in the ROS
        message), by its schema in the bag."""
        if topic not in self._decoders:
            channel = next(c for c in self._channels.values() if c.topic == topic)
            self._decoders[topic] = DecoderFactory().decoder_for("cdr", channel.schema)
        return self._decoders[topic](payload)

    def batches(self, topics: Iterable[str] | None = None, start_ns: int = 0,
                progress=None) -> Iterator[dict[str, TopicMessages]]:
        """Every message of `topics` (default all) with log time >= start_ns, in batches in
        log-time order: topic -> TopicMessages. `progress(log_time_ns)` is called after
        each chunk with how far the bag has been read."""
        wanted = {cid for cid, c in self._channels.items()
                  if topics is None or c.topic in set(topics)}
        pending: dict[str, list[_Piece]] = {}  # by topic: all its channels' messages
        held, handed_on_ns = 0, -1
        with open(self.path, "rb") as stream:
            sources = (self._windows(stream, wanted) if self._unchunked
                       else self._chunk_sources(stream, wanted, start_ns))
            source = next(sources, None)
            while source is not None:
                _, pieces = source
                source = next(sources, None)  # its first log time bounds what is complete
                horizon_ns = _ALL_TIME if source is None else source[0]
                for channel_id, piece in pieces:
                    if len(piece.log_time_ns) and piece.log_time_ns[0] < handed_on_ns:
                        raise BagError(f"bag {self.bag_dir}: {self.path.name} has messages "
                                       "out of time order beyond a window of its data section")
                    pending.setdefault(self._channels[channel_id].topic, []).append(piece)
                    held += len(piece.log_time_ns)
                if progress is not None:
                    progress(min(horizon_ns, self.end_ns))
                if held >= BATCH_MESSAGES or horizon_ns == _ALL_TIME:
                    batch, held = self._hand_on(pending, horizon_ns, start_ns)
                    handed_on_ns = horizon_ns
                    if batch:
                        yield batch

    def _chunk_sources(self, stream, wanted: set[int], start_ns: int) -> Iterator[tuple]:
        """(first log time, [(channel id, _Piece)]) of each chunk holding wanted messages at
        or after start_ns, in time order."""
        chunks = [c for c in self._chunks if c.message_end_time >= start_ns
                  and (not c.message_index_offsets or wanted & set(c.message_index_offsets))]
        in_file = {offset: rank for rank, offset in
                   enumerate(sorted(c.chunk_start_offset for c in chunks))}
        for chunk in chunks:
            yield chunk.message_start_time, list(self._read_chunk(
                stream, chunk, in_file[chunk.chunk_start_offset], wanted))

    def _windows(self, stream, wanted: set[int]) -> Iterator[tuple]:
        """Like _chunk_sources, for messages outside chunks: the data section read
        WINDOW_BYTES at a time, a window of whole records each (in file order)."""
        stream.seek(0, 2)
        size = stream.tell()
        stream.seek(size - len(MAGIC) - _FOOTER_CONTENT_SIZE)
        (summary_start,) = struct.unpack("<Q", stream.read(8))
        stream.seek(len(MAGIC))
        _, header_length = _RECORD_PREFIX.unpack(stream.read(_RECORD_PREFIX.size))
        at = len(MAGIC) + _RECORD_PREFIX.size + header_length
        end = summary_start or size - len(MAGIC) - _RECORD_PREFIX.size - _FOOTER_CONTENT_SIZE
        stream.seek(at)
        carried, rank = b"", 0
        while at < end:
            block = stream.read(min(WINDOW_BYTES, end - at))
            at += len(block)
            records = carried + block
            located, whole = _walked_messages(records, wanted)
            carried = records[whole:]
            data = np.frombuffer(records, np.uint8)[:whole]
            pieces = list(_pieces(data, located, rank))
            rank += 1
            if pieces:
                yield min(int(piece.log_time_ns[0]) for _, piece in pieces), pieces
        if carried:
            raise BagError(f"bag {self.bag_dir}: {self.path.name} ends inside a record")

    def raw_messages(self, topics: Iterable[str] | None = None,
                     start_ns: int = 0) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log_time_ns, CDR bytes) of every message of `topics` (default all) with
        log time >= start_ns, in log-time order (ties in file order)."""
        for batch in self.batches(topics, start_ns):
            names, parts = list(batch), list(batch.values())
            log_time_ns = np.concatenate([p.log_time_ns for p in parts])
            played = np.lexsort((np.concatenate([p.order for p in parts]), log_time_ns))
            part = np.repeat(np.arange(len(parts)), [len(p) for p in parts])[played]
            row = np.concatenate([np.arange(len(p)) for p in parts])[played]
            for time_ns, k, i in zip(log_time_ns[played].tolist(), part.tolist(),
                                     row.tolist(), strict=True):
                messages = parts[k]
                yield names[k], time_ns, (messages.rows[i].tobytes()
                                          if messages.rows is not None
                                          else messages.payloads[i])

    def _hand_on(self, pending: dict[str, list[_Piece]], horizon_ns: int,
                 start_ns: int) -> tuple[dict[str, TopicMessages], int]:
        """The pending messages before `horizon_ns`, by topic; what stays pending (in
        place) and how many messages that is."""
        batch, held = {}, 0
        for topic, pieces in pending.items():
            ready, later = [], []
            for piece in pieces:
                rest = piece.split(horizon_ns)
                ready.append(piece)
                if rest is not None:
                    later.append(rest)
                    held += len(rest.log_time_ns)
            pieces[:] = later
            messages = _merge([p for p in ready if len(p.log_time_ns)], start_ns)
            if messages is not None:
                batch[topic] = messages
        return batch, held

    def _read_chunk(self, stream, chunk, rank_in_file: int, wanted: set[int]):
        """(channel id, _Piece) of the wanted channels' messages in one chunk, the
        `rank_in_file`-th of the file."""
        stream.seek(chunk.chunk_start_offset)
        raw = stream.read(chunk.chunk_length + chunk.message_index_length)
        if len(raw) < chunk.chunk_length:
            raise BagError(f"bag {self.bag_dir}: {self.path.name} ends inside a chunk")
        records = _decompressed_records(raw[:chunk.chunk_length], self.bag_dir)
        data = np.frombuffer(records, np.uint8)
        if chunk.message_index_offsets:
            located = _indexed_messages(raw, chunk, wanted)
        else:
            located, _ = _walked_messages(records, wanted)
        yield from _pieces(data, located, rank_in_file)


def _pieces(data: np.ndarray, located: dict[int, tuple], rank_in_file: int) -> Iterator[tuple]:
    """(channel id, _Piece) of the located messages (log times, record offsets) in `data`,
    the `rank_in_file`-th chunk or window of the file."""
    for channel_id, (log_time_ns, start) in located.items():
        record_length = _u64_at(data, start + 1)
        yield channel_id, _Piece(data, log_time_ns, (rank_in_file << _ORDER_SHIFT) + start,
                                 start + _MESSAGE_DATA_START,
                                 record_length - _MESSAGE_FIELDS_SIZE)


def _merge(pieces: list[_Piece], start_ns: int) -> TopicMessages | None:
    """One topic's pieces as TopicMessages in log-time order, those before start_ns left out."""
    if not pieces:
        return None
    log_time_ns = np.concatenate([p.log_time_ns for p in pieces])
    order = np.concatenate([p.order for p in pieces])
    lengths = np.concatenate([p.length for p in pieces])
    keep = np.lexsort((order, log_time_ns))
    keep = keep[log_time_ns[keep] >= start_ns]
    if not len(keep):
        return None
    if lengths.min() == lengths.max():
        rows = np.concatenate([p.rows(int(lengths[0])) for p in pieces])
        return TopicMessages(log_time_ns[keep], order[keep], rows[keep], None)
    payloads = [payload for p in pieces for payload in p.payloads()]
    return TopicMessages(log_time_ns[keep], order[keep], None,
                         [payloads[i] for i in keep.tolist()])


def _decompressed_records(chunk_record: bytes, bag_dir: Path) -> bytes:
    """A Chunk record's records, decompressed and checked against its CRC."""
    at = _RECORD_PREFIX.size
    _, _, uncompressed_size, crc = _CHUNK_FIELDS.unpack_from(chunk_record, at)
    at += _CHUNK_FIELDS.size
    (name_length,) = struct.unpack_from("<I", chunk_record, at)
    compression = chunk_record[at + 4:at + 4 + name_length].decode()
    at += 4 + name_length
    (records_length,) = struct.unpack_from("<Q", chunk_record, at)
    compressed = chunk_record[at + 8:at + 8 + records_length]
    try:
        if compression == "zstd":
            records = zstandard.ZstdDecompressor().decompress(
                compressed, max_output_size=uncompressed_size)
        elif compression == "lz4":
            records = lz4.frame.decompress(compressed)
        elif compression == "":
            records = compressed
        else:
            raise BagError(f"bag {bag_dir}: unknown chunk compression '{compression}'")
    except (zstandard.ZstdError, RuntimeError) as error:
        raise BagError(f"bag {bag_dir}: a damaged chunk ({error})") from None
    if crc and zlib.crc32(records) != crc:
        raise BagError(f"bag {bag_dir}: a chunk fails its CRC check (the file is damaged)")
    return records


def _indexed_messages(raw: bytes, chunk, wanted: set[int]) -> dict[int, tuple]:
    """Per wanted channel, its messages' log times and record offsets in the chunk, from
    the Message Index records that follow the chunk."""
    located = {}
    for channel_id, file_offset in chunk.message_index_offsets.items():
        if channel_id not in wanted:
            continue
        at = file_offset - chunk.chunk_start_offset
        opcode, _ = _RECORD_PREFIX.unpack_from(raw, at)
        if opcode != _OP_MESSAGE_INDEX:
            raise McapError(f"no message index at offset {file_offset}")
        at += _RECORD_PREFIX.size + 2
        (entries_length,) = struct.unpack_from("<I", raw, at)
        entries = np.frombuffer(raw, "<u8", entries_length // 8, at + 4).reshape(-1, 2)
        located[channel_id] = (entries[:, 0].astype(np.int64), entries[:, 1].astype(np.int64))
    return located


def _walked_messages(records: bytes, wanted: set[int]) -> tuple[dict[int, tuple], int]:
    """Like _indexed_messages, for records without message indexes (a chunk's, or a window
    of a data section); and where the last whole record ends."""
    found: dict[int, tuple[list[int], list[int]]] = {}
    at, end = 0, len(records)
    while at + _RECORD_PREFIX.size <= end:
        opcode, length = _RECORD_PREFIX.unpack_from(records, at)
        if at + _RECORD_PREFIX.size + length > end:
            break  # continued in the next window
        if opcode == _OP_MESSAGE:
            channel_id, _, log_time_ns = struct.unpack_from("<HIQ", records, at + 9)
            if channel_id in wanted:
                times, starts = found.setdefault(channel_id, ([], []))
                times.append(log_time_ns)
                starts.append(at)
        at += _RECORD_PREFIX.size + length
    return {cid: (np.array(times, np.int64), np.array(starts, np.int64))
            for cid, (times, starts) in found.items()}, at


def _rows_at(data: np.ndarray, start: np.ndarray, width: int) -> np.ndarray:
    """The `width` bytes at each offset `start` of `data`, a row each: rows of a view of
    every window of `width` bytes, copied whole (20 x faster than indexing every byte)."""
    windows = np.ndarray((len(data) - width + 1, width), np.uint8, data, 0, (1, 1))
    return windows[start]


def _u64_at(data: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The little-endian uint64 at each offset `start` of `data`, as int64."""
    return _rows_at(data, start, 8).view("<u8").ravel().astype(np.int64)
