"""Fast CDR encoders for the messages the simulator records, without rclpy.

Each encoder returns the bytes `rclpy.serialization.serialize_message` returns for the
equivalent message (rmw_fastrtps, XCDR1 little endian): the 4-byte encapsulation header
b"\\x00\\x01\\x00\\x00", fields aligned to their size counted from the byte after the header,
strings as uint32 length (with the NUL) + UTF-8 bytes + NUL, sequences as uint32 count +
elements. The length is the one rmw_fastrtps reports, not the one it writes:

* fixed-size messages (Float64, Bool, Clock) are rounded up to a multiple of 4 (Bool is 8 bytes);
* every float64 sequence counts its 8-byte alignment even when empty, so a JointState with
  empty arrays carries a few trailing bytes after the last count.

rmw_fastrtps leaves padding and those trailing bytes uninitialised (whatever was in its buffer);
these encoders write zeros there, so the output equals serialize_message's on every byte that
carries data and is fully deterministic. Like rclpy, a string is cut at its first NUL.

Stamps are `sec` (int32, s) and `nanosec` (uint32, ns); values out of range raise struct.error.
"""

from collections.abc import Sequence
from struct import Struct

__all__ = [
    "HEADER",
    "JointStateEncoder",
    "TemperatureEncoder",
    "encode_bool",
    "encode_clock",
    "encode_diagnostic_array",
    "encode_float64",
    "encode_joint_state",
    "encode_string",
    "encode_temperature",
]

HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0

_FLOAT64 = Struct("<4sd")
_CLOCK = Struct("<4siI")
_UINT32 = Struct("<I")
_BOOL_TRUE = HEADER + b"\x01\x00\x00\x00"
_BOOL_FALSE = HEADER + b"\x00\x00\x00\x00"
_CACHE_LIMIT = 256  # encoders kept by encode_joint_state / encode_temperature


def _pad(offset: int, size: int) -> int:
    """Bytes of padding that align `offset` (counted after the header) to `size`."""
    return -offset % size


def _string_body(text: str) -> bytes:
    """UTF-8 bytes of `text` up to its first NUL, with the NUL terminator."""
    if "\0" in text:
        text = text[:text.index("\0")]
    return text.encode() + b"\0"


def _string_field(text: str, offset: int) -> tuple[bytes, int]:
    """Padding to 4 + uint32 length + bytes + NUL for a string starting at `offset`;
    returns (bytes, offset after them)."""
    body = _string_body(text)
    field = bytes(_pad(offset, 4)) + _UINT32.pack(len(body)) + body
    return field, offset + len(field)


def encode_float64(value: float) -> bytes:
    """std_msgs/msg/Float64 with `data` = value (12 bytes)."""
    return _FLOAT64.pack(HEADER, value)


def encode_bool(value: bool) -> bytes:
    """std_msgs/msg/Bool with `data` = bool(value) (8 bytes: 1 + 3 trailing)."""
    return _BOOL_TRUE if value else _BOOL_FALSE


def encode_string(text: str) -> bytes:
    """std_msgs/msg/String with `data` = text, UTF-8 (cut at the first NUL, like rclpy)."""
    if "\0" in text:
        text = text[:text.index("\0")]
    body = text.encode()
    return HEADER + _UINT32.pack(len(body) + 1) + body + b"\0"


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/msg/Clock at sec (s) + nanosec (ns) (12 bytes)."""
    return _CLOCK.pack(HEADER, sec, nanosec)


class TemperatureEncoder:
    """sensor_msgs/msg/Temperature encoder for one fixed header frame_id."""

    __slots__ = ("_frame", "_struct", "frame_id", "temperature_offset")

    def __init__(self, frame_id: str = ""):
        self.frame_id = frame_id
        self._frame, offset = _string_field(frame_id, 8)
        self._struct = Struct(f"<4siI{len(self._frame)}s{_pad(offset, 8)}xdd")
        # The byte offset of `temperature` in the message (the variance follows it).
        self.temperature_offset = self._struct.size - 16

    def encode(self, sec: int, nanosec: int, temperature: float, variance: float) -> bytes:
        """Message stamped sec (s) + nanosec (ns); temperature in degC, variance in degC^2
        (0 = unknown)."""
        return self._struct.pack(HEADER, sec, nanosec, self._frame, temperature, variance)


class JointStateEncoder:
    """sensor_msgs/msg/JointState encoder for fixed joint names and header frame_id.

    The frame_id and name block is encoded once; the layout of the three float64 arrays is
    compiled into one struct.Struct per combination of their lengths and cached.
    """

    __slots__ = ("_array_offsets", "_block", "_offset", "_structs", "as_published", "frame_id",
                 "names")

    def __init__(self, names: Sequence[str] = (), frame_id: str = "",
                 as_published: bool = True):
        """`as_published`: the bytes rclpy publishes, padded to rmw_fastrtps's size
        estimate; else without that trailing padding, which rosbags refuses after an empty
        array (for a message that is only recorded)."""
        self.names = tuple(names)
        self.frame_id = frame_id
        self.as_published = as_published
        block, offset = _string_field(frame_id, 8)
        pieces = [block, bytes(_pad(offset, 4)), _UINT32.pack(len(self.names))]
        offset += len(pieces[1]) + 4
        for name in self.names:
            field, offset = _string_field(name, offset)
            pieces.append(field)
        pieces.append(bytes(_pad(offset, 4)))  # the position count is 4-aligned
        offset += len(pieces[-1])
        self._block = b"".join(pieces)
        self._offset = offset  # after the block, counted from the byte after the header
        self._structs: dict[tuple[int, int, int], Struct] = {}
        self._array_offsets: dict[tuple[int, int, int], tuple[int, int, int]] = {}

    def array_offsets(self, counts: tuple[int, int, int]) -> tuple[int, int, int]:
        """The byte offsets in the message (its header included) of the first position,
        velocity and effort, with arrays of these lengths (an empty array's: where it would
        start)."""
        if counts not in self._array_offsets:
            self._layout(counts)
        return self._array_offsets[counts]

    def _layout(self, counts: tuple[int, int, int]) -> Struct:
        """Struct for arrays of these lengths: count, alignment to 8 only before elements
        (as Fast-CDR writes), trailing zeros up to rmw_fastrtps's size estimate (which aligns
        every array, even empty)."""
        written = estimated = self._offset
        fmt = [f"<4siI{len(self._block)}s"]
        starts = []
        for count in counts:
            fmt.append("I")
            written += 4
            pad = _pad(written, 8) if count else 0
            starts.append(len(HEADER) + written + pad)
            if count:
                fmt.append(f"{pad}x{count}d")
                written += pad + 8 * count
            estimated += 4
            estimated += _pad(estimated, 8) + 8 * count
        if self.as_published:
            fmt.append(f"{estimated - written}x")
        struct = Struct("".join(fmt))
        self._structs[counts] = struct
        self._array_offsets[counts] = tuple(starts)
        return struct

    def encode(self, sec: int, nanosec: int, positions: Sequence[float] = (),
               velocities: Sequence[float] = (), efforts: Sequence[float] = ()) -> bytes:
        """Message stamped sec (s) + nanosec (ns); positions in rad or m, velocities in
        rad/s or m/s, efforts in N*m or N (each empty or one per name, not checked)."""
        counts = (len(positions), len(velocities), len(efforts))
        struct = self._structs.get(counts) or self._layout(counts)
        return struct.pack(HEADER, sec, nanosec, self._block, counts[0], *positions,
                           counts[1], *velocities, counts[2], *efforts)


def encode_diagnostic_array(sec: int, nanosec: int,
                            statuses: Sequence[tuple[int, str, str, str]] = ()) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray stamped sec (s) + nanosec (ns), an empty frame_id,
    one DiagnosticStatus per (level, name, message, hardware_id), each without values."""
    pieces = [_CLOCK.pack(HEADER, sec, nanosec)]
    frame, offset = _string_field("", 8)
    pieces.append(frame)
    pieces.append(bytes(_pad(offset, 4)) + _UINT32.pack(len(statuses)))
    offset += len(pieces[-1])
    for level, name, message, hardware_id in statuses:
        pieces.append(bytes((level,)))
        offset += 1
        for text in (name, message, hardware_id):
            field, offset = _string_field(text, offset)
            pieces.append(field)
        pieces.append(bytes(_pad(offset, 4)) + _UINT32.pack(0))  # no key-values
        offset += len(pieces[-1])
    return b"".join(pieces)


_joint_state_encoders: dict[tuple[str, tuple[str, ...], bool], JointStateEncoder] = {}
_temperature_encoders: dict[str, TemperatureEncoder] = {}


def encode_joint_state(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                       positions: Sequence[float] = (), velocities: Sequence[float] = (),
                       efforts: Sequence[float] = (), as_published: bool = True) -> bytes:
    """sensor_msgs/msg/JointState stamped sec (s) + nanosec (ns); see JointStateEncoder
    (cached per frame_id, names and padding; use one directly in a loop)."""
    key = (frame_id, tuple(names), as_published)
    encoder = _joint_state_encoders.get(key)
    if encoder is None:
        if len(_joint_state_encoders) >= _CACHE_LIMIT:
            _joint_state_encoders.clear()
        encoder = _joint_state_encoders[key] = JointStateEncoder(key[1], frame_id,
                                                                 as_published)
    return encoder.encode(sec, nanosec, positions, velocities, efforts)


def encode_temperature(sec: int, nanosec: int, frame_id: str, temperature: float,
                       variance: float) -> bytes:
    """sensor_msgs/msg/Temperature stamped sec (s) + nanosec (ns); temperature in degC,
    variance in degC^2 (cached TemperatureEncoder per frame_id)."""
    encoder = _temperature_encoders.get(frame_id)
    if encoder is None:
        if len(_temperature_encoders) >= _CACHE_LIMIT:
            _temperature_encoders.clear()
        encoder = _temperature_encoders[frame_id] = TemperatureEncoder(frame_id)
    return encoder.encode(sec, nanosec, temperature, variance)
