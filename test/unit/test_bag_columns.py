"""The column decoder reads a batch of CDR messages as rclpy serialises them: every value
exact, messages of several layouts (other joints, another frame id) in one batch, and
None for what it cannot read (so the caller decodes those one by one)."""

import math
import struct

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.bag.columns import decode_columns

ODD_VALUES = (0.0, -0.0, 1.5e-300, -7.25, 1e300, math.inf, -math.inf)


def rows(messages) -> np.ndarray:
    payloads = [serialize_message(message) for message in messages]
    assert len({len(p) for p in payloads}) == 1, "the batch's messages share one length"
    return np.frombuffer(b"".join(payloads), np.uint8).reshape(len(payloads), -1)


def same_bits(values: np.ndarray, expected) -> bool:
    return values.tobytes() == np.array(expected, np.float64).tobytes()


def test_float64_and_bool_values_are_exact():
    columns = decode_columns("std_msgs/msg/Float64", rows(Float64(data=v) for v in ODD_VALUES))
    assert same_bits(columns["data"], ODD_VALUES)
    nan = decode_columns("std_msgs/msg/Float64", rows([Float64(data=math.nan)]))["data"]
    assert math.isnan(nan[0])
    flags = [True, False, False, True]
    columns = decode_columns("std_msgs/msg/Bool", rows(Bool(data=f) for f in flags))
    assert columns["data"].tolist() == [1.0, 0.0, 0.0, 1.0]


def test_temperatures_of_two_frame_ids_in_one_batch():
    def temperature(frame: str, kelvin: float) -> Temperature:
        message = Temperature(temperature=kelvin, variance=kelvin / 10)
        message.header.frame_id = frame
        message.header.stamp.sec, message.header.stamp.nanosec = int(kelvin), 7
        return message

    # Frame ids of one length: the same message length, another string in it.
    messages = [temperature("clutch", 20.0), temperature("plates", 30.0),
                temperature("clutch", 40.5)]
    columns = decode_columns("sensor_msgs/msg/Temperature", rows(messages))
    assert columns["temperature"].tolist() == [20.0, 30.0, 40.5]
    assert columns["variance"].tolist() == [2.0, 3.0, 4.05]


def joint_state(names, positions, velocities, efforts) -> JointState:
    message = JointState(name=names, position=positions, velocity=velocities, effort=efforts)
    message.header.frame_id = "f"
    return message


def test_joint_states_are_read_by_joint_name_whatever_their_order():
    messages = [joint_state(["base", "follower"], [1.0, 2.0], [3.0, 4.0], [5.0, 6.0]),
                joint_state(["follower", "base"], [-2.0, -1.0], [-4.0, -3.0], [-6.0, -5.0]),
                joint_state(["base", "follower"], [7.0, 8.0], [9.0, 10.0], [11.0, 12.0])]
    columns = decode_columns("sensor_msgs/msg/JointState", rows(messages))
    assert columns["position.base"].tolist() == [1.0, -1.0, 7.0]
    assert columns["velocity.follower"].tolist() == [4.0, -4.0, 10.0]
    assert columns["effort.base"].tolist() == [5.0, -5.0, 11.0]


def test_joint_states_without_efforts_give_nan_where_a_value_is_missing():
    # Two layouts of one length (108 bytes): every value of two joints, or a long first
    # name and only one velocity, no efforts.
    full = joint_state(["a", "b"], [1.0, 2.0], [3.0, 4.0], [5.0, 6.0])
    long_name = "abcde" * 4
    sparse = joint_state([long_name, "b"], [1.5, 2.5], [3.5], [])
    columns = decode_columns("sensor_msgs/msg/JointState", rows([full, sparse]))
    long_positions = columns[f"position.{long_name}"]
    assert long_positions[1] == 1.5 and math.isnan(long_positions[0])
    assert columns["velocity.b"][0] == 4.0 and math.isnan(columns["velocity.b"][1])
    assert math.isnan(columns["effort.b"][1]) and columns["effort.a"][0] == 5.0


def test_big_endian_cdr_and_unknown_types_are_left_to_the_generic_decoder():
    big_endian = np.frombuffer(b"\x00\x00\x00\x00" + struct.pack(">d", 2.0), np.uint8)
    assert decode_columns("std_msgs/msg/Float64", big_endian.reshape(1, -1)) is None
    assert decode_columns("std_msgs/msg/String", rows([Float64(data=1.0)])) is None
