"""Decoding a batch of one topic's CDR messages into arrays at once.

The state messages have fixed layouts: a Float64 is always 12 bytes, and a JointState of
the same joints (or a Temperature of the same frame id) has its numbers at the same offsets
in every message. The layout is found by walking one message (XCDR1, little-endian, as
rclpy serialises: a 4-byte encapsulation header, then each primitive aligned to its size
counted from the end of that header); every message whose other bytes (encapsulation,
strings, counts, padding) equal that one's shares it, and its numbers are read as array
columns. Messages of another layout get their own pass.

Columns by type (of TopicMessages.rows): Float64 and Bool ``data``; Temperature
``temperature`` and ``variance``; JointState ``position.<joint>``, ``velocity.<joint>`` and
``effort.<joint>`` (NaN where a message lacks the joint or the value).
"""

import struct

import numpy as np

_LITTLE_ENDIAN_CDR = b"\x00\x01"
_HEADER_SIZE = 4
"""The encapsulation header; alignment counts from its end."""
_STAMP_SIZE = 8
"""builtin_interfaces/Time: int32 seconds and uint32 nanoseconds."""


class _Walker:
    """Reads one message's layout: where each float64 sits, and what else it holds."""

    def __init__(self, row: bytes):
        self.row = row
        self.at = _HEADER_SIZE
        self.numbers: dict[str, int] = {}  # column -> byte offset of its float64 (or uint8)
        self.free: list[tuple[int, int]] = []  # byte ranges that may differ between messages

    def align(self, size: int) -> None:
        self.at += -(self.at - _HEADER_SIZE) % size

    def u32(self) -> int:
        self.align(4)
        (value,) = struct.unpack_from("<I", self.row, self.at)
        self.at += 4
        return value

    def string(self) -> str:
        length = self.u32()
        text = self.row[self.at:self.at + length - 1].decode()
        self.at += length
        return text

    def header(self) -> None:
        self.align(4)
        self.free.append((self.at, self.at + _STAMP_SIZE))
        self.at += _STAMP_SIZE
        self.string()  # frame_id: fixed bytes

    def float64(self, column: str) -> None:
        self.align(8)
        self.numbers[column] = self.at
        self.free.append((self.at, self.at + 8))
        self.at += 8

    def float64s(self, column: str, names: list[str]) -> None:
        count = self.u32()
        for name in names[:count]:
            self.float64(f"{column}.{name}")
        self.at += 8 * max(0, count - len(names))  # values of no named joint: not read


def _layout(type_name: str, row: bytes) -> _Walker | None:
    """The layout of one message of a type decoded here, else None."""
    if row[:2] != _LITTLE_ENDIAN_CDR:
        return None
    walker = _Walker(row)
    if type_name == "std_msgs/msg/Float64":
        walker.float64("data")
    elif type_name == "std_msgs/msg/Bool":
        walker.numbers["data"] = walker.at
        walker.free.append((walker.at, walker.at + 1))
        walker.at += 1
    elif type_name == "sensor_msgs/msg/Temperature":
        walker.header()
        walker.float64("temperature")
        walker.float64("variance")
    elif type_name == "sensor_msgs/msg/JointState":
        walker.header()
        names = [walker.string() for _ in range(walker.u32())]
        for column in ("position", "velocity", "effort"):
            walker.float64s(column, names)
    else:
        return None
    if walker.at > len(row):
        raise ValueError(f"a {type_name} message ends early")
    return walker


def decodes(type_name: str) -> bool:
    """Whether `decode_columns` reads this type."""
    return type_name in ("std_msgs/msg/Float64", "std_msgs/msg/Bool",
                         "sensor_msgs/msg/Temperature", "sensor_msgs/msg/JointState")


def decode_columns(type_name: str, rows: np.ndarray) -> dict[str, np.ndarray] | None:
    """Columns of every message in `rows` ((messages, bytes) uint8, equal lengths), or None
    when a message is not little-endian CDR of a type read here."""
    columns: dict[str, np.ndarray] = {}
    todo = np.arange(len(rows))
    while len(todo):
        walker = _layout(type_name, rows[todo[0]].tobytes())
        if walker is None:
            return None
        fixed = np.full(rows.shape[1], 0xFF, np.uint8)  # a mask of the bytes to compare
        for start, end in walker.free:
            fixed[start:end] = 0
        candidates = rows if len(todo) == len(rows) else rows[todo]
        same = ~((candidates ^ candidates[0]) & fixed).any(axis=1)
        members, todo = todo[same], todo[~same]
        for column, offset in walker.numbers.items():
            if column not in columns:
                columns[column] = np.full(len(rows), np.nan)
            columns[column][members] = _values(type_name, rows[members], offset)
    return columns


def _values(type_name: str, rows: np.ndarray, offset: int) -> np.ndarray:
    if type_name == "std_msgs/msg/Bool":
        return (rows[:, offset] != 0).astype(np.float64)
    return rows[:, offset:offset + 8].copy().view("<f8").ravel()


# The state types with a std_msgs/Header first, whose stamps header_stamps_ns reads.
STAMPED_TYPES = ("sensor_msgs/msg/JointState", "sensor_msgs/msg/Temperature")


def header_stamps_ns(rows: np.ndarray | None, payloads: list[bytes]) -> np.ndarray:
    """The header stamp (int32 s, uint32 ns after the 4-byte encapsulation header) of each
    little-endian CDR message with a std_msgs/Header first (STAMPED_TYPES), ns."""
    if rows is not None:
        stamps = rows[:, _HEADER_SIZE:_HEADER_SIZE + _STAMP_SIZE].copy()
    else:
        stamps = np.frombuffer(b"".join(p[_HEADER_SIZE:_HEADER_SIZE + _STAMP_SIZE]
                                        for p in payloads), np.uint8).reshape(-1, _STAMP_SIZE)
    seconds = stamps[:, :4].copy().view("<i4").ravel().astype(np.int64)
    nanoseconds = stamps[:, 4:].copy().view("<u4").ravel().astype(np.int64)
    return seconds * 1_000_000_000 + nanoseconds
