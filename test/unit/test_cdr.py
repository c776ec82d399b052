"""msg_adapters.messages.cdr against rclpy.serialization: same length, same bytes wherever
rmw_fastrtps writes data, zeros where it leaves padding uninitialised; deserialize_message
round trip."""

import math
import random
import struct
from array import array

import numpy
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64, String

from msg_adapters.messages import cdr

SEED = 20240611
INT32 = (-(2**31), -1, 0, 1, 2**31 - 1)
UINT32 = (0, 1, 999_999_999, 2**32 - 1)
SPECIAL_BITS = (
    0x0000000000000000,  # 0.0
    0x8000000000000000,  # -0.0
    0x0000000000000001,  # smallest subnormal
    0x800FFFFFFFFFFFFF,  # largest negative subnormal
    0x0010000000000000,  # smallest normal
    0x7FEFFFFFFFFFFFFF,  # largest finite
    0xFFEFFFFFFFFFFFFF,  # most negative finite
    0x3FF0000000000000,  # 1.0
    0x7FF0000000000000,  # inf
    0xFFF0000000000000,  # -inf
    0x7FF8000000000000,  # quiet nan
    0xFFF8000000000000,  # negative quiet nan
    0x7FF8DEADBEEF0001,  # nan with payload
    0x7FF0000000000001,  # signalling nan
)
# UTF-8 lengths 1, 2, 3 and 4 bytes
CHARS = ("a", "Z", "_", "/", "\u00e9", "\u00df", "\u20ac", "\u6e29", "\U0001f600")
ASCII_TEXTS = ["abcdefghi"[:n] for n in range(10)]


def bits_to_float(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def float_bits(value: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", value))[0]


SPECIALS = [bits_to_float(bits) for bits in SPECIAL_BITS]


def random_float(rng: random.Random) -> float:
    """Mostly uniformly random bit patterns (any exponent, incl. subnormals and nan payloads),
    sometimes a special value or a plain physical number."""
    pick = rng.random()
    if pick < 0.2:
        return rng.choice(SPECIALS)
    if pick < 0.4:
        return rng.uniform(-1e3, 1e3)
    return bits_to_float(rng.getrandbits(64))


def random_text(rng: random.Random, max_bytes: int = 9) -> str:
    """Random mix of 1..4-byte UTF-8 characters, at most `max_bytes` bytes long."""
    text = ""
    while True:
        char = rng.choice(CHARS)
        if len((text + char).encode()) > max_bytes or rng.random() < 0.15:
            return text
        text += char


def same_floats(a, b) -> bool:
    return [float_bits(x) for x in a] == [float_bits(y) for y in b]


class Reference:
    """Slow CDR writer in Fast-CDR's write order that records every padding byte it adds."""

    def __init__(self):
        self.data = bytearray(cdr.HEADER)
        self.padding: set[int] = set()

    def align(self, size: int) -> None:
        while (len(self.data) - 4) % size:
            self.padding.add(len(self.data))
            self.data.append(0)

    def put(self, fmt: str, value) -> None:
        self.align(struct.calcsize(fmt))
        self.data += struct.pack("<" + fmt, value)

    def string(self, text: str) -> None:
        body = text.split("\0")[0].encode() + b"\0"
        self.put("I", len(body))
        self.data += body

    def doubles(self, values) -> None:
        self.put("I", len(values))
        for value in values:
            self.put("d", value)

    def stamp(self, sec: int, nanosec: int) -> None:
        self.put("i", sec)
        self.put("I", nanosec)


def check(encoded: bytes, message, reference: Reference) -> None:
    """`encoded` is the reference (zero padded up to rclpy's length) and equals rclpy's output
    with the reference's padding and the unwritten tail zeroed."""
    expected = serialize_message(message)
    assert len(encoded) == len(expected)
    written = len(reference.data)
    assert len(expected) - written < 16
    assert encoded == bytes(reference.data) + bytes(len(expected) - written)
    masked = bytes(0 if i in reference.padding or i >= written else byte
                   for i, byte in enumerate(expected))
    assert encoded == masked


def test_header_and_known_bytes():
    assert cdr.HEADER == b"\x00\x01\x00\x00"
    assert cdr.encode_float64(1.0) == bytes.fromhex("00010000000000000000f03f")
    assert cdr.encode_bool(True) == bytes.fromhex("0001000001000000")
    assert cdr.encode_string("ab") == bytes.fromhex("0001000003000000616200")
    assert cdr.encode_clock(1, 2) == bytes.fromhex("000100000100000002000000")
    # empty float64 arrays still count their alignment: 8 zero bytes after the last count
    assert cdr.encode_joint_state(0, 0, "", []) == bytes.fromhex(
        "00010000" "0000000000000000" "0100000000000000" + "00000000" * 4 + "00" * 8)


def test_float64():
    rng = random.Random(SEED)
    values = SPECIALS + [float(n) for n in (-3, 0, 7)] + [random_float(rng) for _ in range(400)]
    for value in values:
        encoded = cdr.encode_float64(value)
        reference = Reference()
        reference.put("d", value)
        check(encoded, Float64(data=value), reference)
        assert float_bits(deserialize_message(encoded, Float64).data) == float_bits(value)
    assert cdr.encode_float64(3) == cdr.encode_float64(3.0)


@pytest.mark.parametrize("value", [False, True])
def test_bool(value):
    encoded = cdr.encode_bool(value)
    reference = Reference()
    reference.put("?", value)
    check(encoded, Bool(data=value), reference)
    assert len(encoded) == 8
    assert deserialize_message(encoded, Bool).data is value
    assert cdr.encode_bool(int(value)) == encoded


def test_string():
    rng = random.Random(SEED)
    texts = ASCII_TEXTS + [random_text(rng, 12) for _ in range(300)]
    texts += ["ab\0cd", "\0", "\u00e9\0x", "x" * 1000]  # rclpy keeps what precedes a NUL
    for text in texts:
        encoded = cdr.encode_string(text)
        reference = Reference()
        reference.string(text)
        check(encoded, String(data=text), reference)
        assert deserialize_message(encoded, String).data == text.split("\0")[0]


def test_clock():
    rng = random.Random(SEED)
    stamps = [(s, n) for s in INT32 for n in UINT32]
    stamps += [(rng.randint(-(2**31), 2**31 - 1), rng.getrandbits(32)) for _ in range(200)]
    for sec, nanosec in stamps:
        encoded = cdr.encode_clock(sec, nanosec)
        reference = Reference()
        reference.stamp(sec, nanosec)
        check(encoded, Clock(clock=Time(sec=sec, nanosec=nanosec)), reference)
        decoded = deserialize_message(encoded, Clock).clock
        assert (decoded.sec, decoded.nanosec) == (sec, nanosec)


def test_temperature():
    rng = random.Random(SEED)
    frames = ASCII_TEXTS + [random_text(rng) for _ in range(40)] + ["oil\0sump", "\u6e29\u5ea6"]
    for frame_id in frames:
        encoder = cdr.TemperatureEncoder(frame_id)
        for _ in range(8):
            sec, nanosec = rng.choice(INT32), rng.choice(UINT32)
            temperature, variance = random_float(rng), random_float(rng)
            encoded = cdr.encode_temperature(sec, nanosec, frame_id, temperature, variance)
            assert encoder.encode(sec, nanosec, temperature, variance) == encoded
            message = Temperature(temperature=temperature, variance=variance)
            message.header.stamp = Time(sec=sec, nanosec=nanosec)
            message.header.frame_id = frame_id
            reference = Reference()
            reference.stamp(sec, nanosec)
            reference.string(frame_id)
            reference.put("d", temperature)
            reference.put("d", variance)
            check(encoded, message, reference)
            decoded = deserialize_message(encoded, Temperature)
            assert decoded.header.frame_id == frame_id.split("\0")[0]
            assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (sec, nanosec)
            assert same_floats([decoded.temperature, decoded.variance], [temperature, variance])


def joint_state_cases():
    """Frame ids and names of 0..9 UTF-8 bytes (every offset mod 8), 0..3 joints, each array of
    any length 0..3 (empty efforts, and lengths that differ from the name count)."""
    rng = random.Random(SEED)
    frames = ASCII_TEXTS + [random_text(rng) for _ in range(10)] + ["base\0link"]
    cases = []
    for frame_id in frames:
        for joints in range(4):
            names = [rng.choice((rng.choice(ASCII_TEXTS), random_text(rng)))
                     for _ in range(joints)]
            for lengths in [(joints, joints, joints), (joints, joints, 0)] + [
                    tuple(rng.randint(0, 3) for _ in range(3)) for _ in range(6)]:
                arrays = [[random_float(rng) for _ in range(n)] for n in lengths]
                cases.append((frame_id, names, *arrays))
    for n in range(10):  # every name length at every position of a 3-joint block
        cases.append(("", [ASCII_TEXTS[n], ASCII_TEXTS[(n + 3) % 10], ASCII_TEXTS[9 - n]],
                      [1.0, 2.0, 3.0], [], [-0.0]))
    return cases


def check_joint_state(encoded, sec, nanosec, frame_id, names, positions, velocities, efforts):
    message = JointState(name=names, position=positions, velocity=velocities, effort=efforts)
    message.header.stamp = Time(sec=sec, nanosec=nanosec)
    message.header.frame_id = frame_id
    reference = Reference()
    reference.stamp(sec, nanosec)
    reference.string(frame_id)
    reference.put("I", len(names))
    for name in names:
        reference.string(name)
    for values in (positions, velocities, efforts):
        reference.doubles(values)
    check(encoded, message, reference)


def test_joint_state():
    rng = random.Random(SEED)
    for frame_id, names, positions, velocities, efforts in joint_state_cases():
        sec, nanosec = rng.choice(INT32), rng.choice(UINT32)
        encoded = cdr.encode_joint_state(sec, nanosec, frame_id, names, positions, velocities,
                                         efforts)
        encoder = cdr.JointStateEncoder(names, frame_id)
        assert encoder.encode(sec, nanosec, positions, velocities, efforts) == encoded
        check_joint_state(encoded, sec, nanosec, frame_id, names, positions, velocities,
                          efforts)
        decoded = deserialize_message(encoded, JointState)
        assert decoded.header.frame_id == frame_id.split("\0")[0]
        assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (sec, nanosec)
        assert decoded.name == [name.split("\0")[0] for name in names]
        assert same_floats(decoded.position, positions)
        assert same_floats(decoded.velocity, velocities)
        assert same_floats(decoded.effort, efforts)


def test_joint_state_encoder_reuse_and_array_types():
    encoder = cdr.JointStateEncoder(["base", "follower"], "clutch")
    assert encoder.names == ("base", "follower") and encoder.frame_id == "clutch"
    first = encoder.encode(5, 6, [1.0, 2.0], [3.0, 4.0], [-5.0, 5.0])
    assert encoder.encode(5, 6, (1.0, 2.0), array("d", [3.0, 4.0]),
                          numpy.array([-5.0, 5.0])) == first
    assert encoder.encode(5, 6, [1, 2], [3, 4], [-5, 5]) == first
    assert encoder.encode(5, 6, [1.0, 2.0], [3.0, 4.0]) == encoder.encode(
        5, 6, [1.0, 2.0], [3.0, 4.0], [])
    check_joint_state(first, 5, 6, "clutch", ["base", "follower"], [1.0, 2.0], [3.0, 4.0],
                      [-5.0, 5.0])


def test_encoder_caches_stay_correct_past_their_limit():
    for n in range(cdr._CACHE_LIMIT + 20):
        frame_id = f"f{n}"
        assert cdr.encode_temperature(1, 2, frame_id, 20.0, 0.0) == cdr.TemperatureEncoder(
            frame_id).encode(1, 2, 20.0, 0.0)
        assert cdr.encode_joint_state(1, 2, frame_id, ["j"], [1.0]) == cdr.JointStateEncoder(
            ["j"], frame_id).encode(1, 2, [1.0])
    assert len(cdr._temperature_encoders) <= cdr._CACHE_LIMIT
    assert len(cdr._joint_state_encoders) <= cdr._CACHE_LIMIT


@pytest.mark.parametrize("stamp", [(2**31, 0), (-(2**31) - 1, 0), (0, -1), (0, 2**32)])
def test_stamp_out_of_range_raises(stamp):
    with pytest.raises(struct.error):
        cdr.encode_clock(*stamp)
    with pytest.raises(struct.error):
        cdr.encode_temperature(*stamp, "", 0.0, 0.0)
    with pytest.raises(struct.error):
        cdr.encode_joint_state(*stamp, "", [])


def test_non_numbers_raise():
    with pytest.raises(struct.error):
        cdr.encode_float64("1.0")
    with pytest.raises(struct.error):
        cdr.JointStateEncoder(["a"]).encode(0, 0, [math.pi, None])


def test_diagnostic_array():
    rng = random.Random(SEED)
    for count in range(4):
        for _ in range(10):
            sec, nanosec = rng.choice(INT32), rng.choice(UINT32)
            statuses = [(rng.randint(0, 3), random_text(rng), random_text(rng), random_text(rng))
                        for _ in range(count)]
            encoded = cdr.encode_diagnostic_array(sec, nanosec, statuses)
            message = DiagnosticArray()
            message.header.stamp = Time(sec=sec, nanosec=nanosec)
            reference = Reference()
            reference.stamp(sec, nanosec)
            reference.string("")
            reference.put("I", count)
            for level, name, text, hardware_id in statuses:
                message.status.append(DiagnosticStatus(level=bytes((level,)), name=name,
                                                       message=text, hardware_id=hardware_id))
                reference.put("B", level)
                for field in (name, text, hardware_id):
                    reference.string(field)
                reference.put("I", 0)
            check(encoded, message, reference)
            decoded = deserialize_message(encoded, DiagnosticArray)
            assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (sec, nanosec)
            assert [(s.level[0], s.name, s.message, s.hardware_id, list(s.values))
                    for s in decoded.status] == [(*status, []) for status in statuses]


def test_the_offsets_given_are_those_of_the_values_in_the_encoded_message():
    """A value written at the offset an encoder gives reads back from that field."""
    rng = random.Random(SEED)
    for frame_id, names, positions, velocities, efforts in joint_state_cases():
        encoder = cdr.JointStateEncoder(names, frame_id)
        counts = (len(positions), len(velocities), len(efforts))
        encoded = bytearray(encoder.encode(1, 2, positions, velocities, efforts))
        offsets = encoder.array_offsets(counts)
        arrays = [list(positions), list(velocities), list(efforts)]
        for array_values, offset in zip(arrays, offsets, strict=True):
            for index in range(len(array_values)):
                array_values[index] = rng.uniform(-1e3, 1e3)
                struct.pack_into("<d", encoded, offset + 8 * index, array_values[index])
        decoded = deserialize_message(bytes(encoded), JointState)
        assert same_floats(decoded.position, arrays[0])
        assert same_floats(decoded.velocity, arrays[1])
        assert same_floats(decoded.effort, arrays[2])
    for frame_id in ASCII_TEXTS + ["\u6e29\u5ea6"]:
        encoder = cdr.TemperatureEncoder(frame_id)
        encoded = bytearray(encoder.encode(1, 2, 20.0, 0.0))
        struct.pack_into("<dd", encoded, encoder.temperature_offset, 31.5, 0.25)
        decoded = deserialize_message(bytes(encoded), Temperature)
        assert (decoded.temperature, decoded.variance) == (31.5, 0.25)
