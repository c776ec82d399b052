"""The node's state messages, as CDR bytes, decoded into PlantState and History.

Each topic's layout (where each value sits) is read once from its first message and then
applies to every message of the topic: the node's encoders (msg_adapters/messages/cdr.py)
write fixed joint names and frame ids, so nothing moves. One period decodes with struct, a
history with numpy over all rows at once.
"""

import dataclasses
import struct

import numpy as np

from clutch_sim.run.plant_state import (
    CLUTCH_FIELDS,
    SINGLE_CLUTCH,
    ClutchHistory,
    ClutchState,
    History,
    PlantState,
    ShaftHistory,
    ShaftState,
    SpringHistory,
    SpringState,
    kelvin,
)
from clutch_sim.run.signals import KELVIN_AT_ZERO_CELSIUS, SPRING_TOPICS, TRUTH_PREFIX
from clutch_sim.sim_time import NS_PER_S, to_s
from msg_adapters.testing.records import TopicRecords

_BOOLS = ("locked", "engaged", "faulted")
_CLUTCH_FIELD_ORDER = [field.name for field in dataclasses.fields(ClutchState)]
_HEADER_BYTES = 4  # CDR encapsulation; alignment counts from the byte after it
_STAMP_OFFSET = _HEADER_BYTES  # int32 sec, uint32 nanosec: the first field of a Header
_UINT32 = struct.Struct("<I")


class _Field:
    """`count` values of `code` ('d' float64, 'I' uint32, 'B' uint8) at byte `offset`."""

    __slots__ = ("_dtype", "_struct", "offset")

    def __init__(self, offset: int, count: int, code: str):
        self.offset = offset
        self._struct = struct.Struct(f"<{count}{code}")
        self._dtype = np.dtype("<" + {"d": "f8", "I": "u4", "B": "u1"}[code])

    def read(self, buffer, start: int = 0) -> tuple:
        """From the message starting at byte `start` of `buffer`."""
        return self._struct.unpack_from(buffer, start + self.offset)

    def column(self, matrix: np.ndarray) -> np.ndarray:
        """This field of every row of `matrix` (rows of message bytes): (rows, count)."""
        end = self.offset + self._struct.size
        return np.ascontiguousarray(matrix[:, self.offset:end]).view(self._dtype)


_STAMP = _Field(_STAMP_OFFSET, 2, "I")  # sec (>= 0 here), nanosec
_FLOAT64 = _Field(_HEADER_BYTES, 1, "d")  # std_msgs/Float64's data


class _Cursor:
    """Reads a CDR message's layout field by field."""

    def __init__(self, raw: bytes, offset: int):
        self.raw, self.offset = raw, offset

    def align(self, size: int) -> None:
        self.offset += -(self.offset - _HEADER_BYTES) % size

    def uint32(self) -> int:
        self.align(4)
        (value,) = _UINT32.unpack_from(self.raw, self.offset)
        self.offset += 4
        return value

    def string(self) -> str:
        size = self.uint32()  # with the NUL
        text = self.raw[self.offset:self.offset + size - 1].decode()
        self.offset += size
        return text

    def doubles(self) -> _Field:
        count = self.uint32()
        if count:
            self.align(8)
        field = _Field(self.offset, count, "d")
        self.offset += 8 * count
        return field


def _joint_state_layout(raw: bytes) -> tuple[tuple[str, ...], _Field, _Field, _Field]:
    """(joint names, position, velocity and effort fields) of a JointState."""
    cursor = _Cursor(raw, _STAMP_OFFSET + 8)
    cursor.string()  # frame_id
    names = tuple(cursor.string() for _ in range(cursor.uint32()))
    return names, cursor.doubles(), cursor.doubles(), cursor.doubles()


def _temperature_field(raw: bytes) -> _Field:
    cursor = _Cursor(raw, _STAMP_OFFSET + 8)
    cursor.string()  # frame_id
    cursor.align(8)
    return _Field(cursor.offset, 1, "d")


def owner_of(role: str) -> tuple[str, str]:
    """(clutch or spring name, topic) of a state role: 'c1/locked' or the single 'locked',
    ground truth 'truth/c1/wear' or 'truth/wear', a spring's 'halfshaft/torque'."""
    owner, _, topic = role.removeprefix(TRUTH_PREFIX).rpartition("/")
    return owner or SINGLE_CLUTCH, topic


class StateDecoder:
    """Decodes the periods of one plant, whose state roles are `roles` (as state_types
    names them), whose shafts are `shaft_names` (joint_states may list actuators after
    them), whose springs are `spring_names` and whose impairments' exact values are on
    `truth_roles` (impairment name -> its Float64 role)."""

    def __init__(self, roles, shaft_names: tuple[str, ...], spring_names: tuple[str, ...] = (),
                 truth_roles: dict[str, str] | None = None):
        self.shaft_names = tuple(shaft_names)
        self.truth_roles = dict(truth_roles or {})
        self.clutch_roles: dict[str, dict[str, str]] = {}  # clutch -> field -> role
        self.spring_roles: dict[str, dict[str, str]] = {name: {} for name in spring_names}
        for role in roles:
            if role == "joint_states":
                continue
            owner, topic = owner_of(role)
            if owner in self.spring_roles:
                self.spring_roles[owner][SPRING_TOPICS[topic]] = role
            else:
                self.clutch_roles.setdefault(owner, {})[CLUTCH_FIELDS[topic]] = role
        self._fields: dict[str, _Field] = {}
        self._joints: tuple[_Field, _Field, _Field] | None = None
        self._shaft_index: list[int] = []

    def _layout(self, records: dict[str, TopicRecords]) -> None:
        """Read every topic's layout from its first message."""
        names, *self._joints = _joint_state_layout(records["joint_states"].record(0))
        missing = [name for name in self.shaft_names if name not in names]
        if missing:
            raise ValueError(f"joint_states lists {', '.join(names)}: no {', '.join(missing)}")
        self._shaft_index = [names.index(name) for name in self.shaft_names]
        for fields in self.clutch_roles.values():
            for field, role in fields.items():
                self._fields[role] = (_temperature_field(records[role].record(0))
                                      if field == "temperature_k"
                                      else _Field(_HEADER_BYTES, 1, "B" if field in _BOOLS
                                                  else "d"))
        for fields in self.spring_roles.values():
            for role in fields.values():
                self._fields[role] = _FLOAT64
        # Per clutch, its topics in ClutchState's field order (those it has), and how each
        # value converts: one pass per period.
        self._plans = [(clutch, [(field, roles[field], records[roles[field]],
                                  self._fields[roles[field]],
                                  bool if field in _BOOLS else
                                  kelvin if field == "temperature_k" else None)
                                 for field in _CLUTCH_FIELD_ORDER if field in roles])
                       for clutch, roles in self.clutch_roles.items()]

    def state(self, records: dict[str, TopicRecords], indexes: dict[str, int],
              dropped: frozenset[str] = frozenset()) -> PlantState:
        """The period whose record in each topic is at `indexes` (read in place: a test
        that steps period by period decodes every period); `dropped`: the topics it dropped
        (their records at `indexes`: the last ones before it)."""
        if self._joints is None:
            self._layout(records)
        joints = records["joint_states"]
        data, start = joints.data, indexes["joint_states"] * joints.record_size
        sec, nanosec = _STAMP.read(data, start)
        positions, speeds, efforts = (field.read(data, start) for field in self._joints)
        shafts = {name: ShaftState(positions[i], speeds[i], efforts[i])
                  for name, i in zip(self.shaft_names, self._shaft_index, strict=True)}
        clutches = {}
        for clutch, plan in self._plans:
            values = {}
            for name, role, topic, field, convert in plan:
                (value,) = field.read(topic.data, indexes[role] * topic.record_size)
                values[name] = value if convert is None else convert(value)
            clutches[clutch] = ClutchState(**values)
        springs = {spring: SpringState(**{
            field: self._fields[role].read(records[role].data,
                                           indexes[role] * records[role].record_size)[0]
            for field, role in fields.items()}) for spring, fields in self.spring_roles.items()}
        truth = {name: _FLOAT64.read(records[role].data,
                                     indexes[role] * records[role].record_size)[0]
                 for name, role in self.truth_roles.items()}
        stamp_ns = sec * NS_PER_S + nanosec
        return PlantState(to_s(stamp_ns), shafts, clutches, springs, stamp_ns=stamp_ns,
                          truth=truth, dropped=dropped)

    def history(self, records: dict[str, TopicRecords], rows: dict[str, np.ndarray]) -> History:
        """The periods whose records in each topic are at `rows` (one array per topic)."""
        if not len(rows["joint_states"]):
            return self._empty_history()
        if self._joints is None:
            self._layout(records)
        joints = records["joint_states"].matrix(rows["joint_states"])
        stamps = _STAMP.column(joints).astype(np.int64)
        time_s = to_s(stamps[:, 0] * NS_PER_S + stamps[:, 1])
        positions, speeds, efforts = (field.column(joints) for field in self._joints)
        shafts = {name: ShaftHistory(positions[:, i].copy(), speeds[:, i].copy(),
                                     efforts[:, i].copy())
                  for name, i in zip(self.shaft_names, self._shaft_index, strict=True)}
        clutches = {}
        for clutch, fields in self.clutch_roles.items():
            values = {}
            for field, role in fields.items():
                column = self._fields[role].column(records[role].matrix(rows[role]))[:, 0]
                values[field] = (column.astype(bool) if field in _BOOLS else
                                 column + KELVIN_AT_ZERO_CELSIUS if field == "temperature_k"
                                 else column)
            clutches[clutch] = ClutchHistory(**values)
        springs = {spring: SpringHistory(**{
            field: self._fields[role].column(records[role].matrix(rows[role]))[:, 0]
            for field, role in fields.items()}) for spring, fields in self.spring_roles.items()}
        return History(time_s, shafts, clutches, springs)

    def _empty_history(self) -> History:
        empty = np.empty(0)
        return History(empty, {name: ShaftHistory(empty, empty, empty)
                               for name in self.shaft_names},
                       {clutch: ClutchHistory(**{field: empty.astype(bool) if field in _BOOLS
                                                 else empty for field in fields})
                        for clutch, fields in self.clutch_roles.items()},
                       {spring: SpringHistory(empty, empty) for spring in self.spring_roles})
