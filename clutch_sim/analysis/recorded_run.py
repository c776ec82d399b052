"""A recorded run read back from its bag: parameters, scenario, and every tick with the
commands and events it applied and the state it published, streamed block by block.

A block is a batch of the bag (clutch_sim.bag.stream) as arrays: one entry per tick (a
time with any state, truth or event message: a dropped joint_states loses no tick), every
signal a float64 column, and the few ticks that took inputs listed beside. Reviewing or
re-simulating an hour costs a few blocks of memory. An impaired run's signals are the
plant's exact values (clutch_sim.analysis.exact_states), what it published beside.
"""

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from clutch_sim.analysis.exact_states import ExactStates, PublishedStates
from clutch_sim.bag import BagError
from clutch_sim.bag.columns import STAMPED_TYPES, decode_columns, decodes, header_stamps_ns
from clutch_sim.bag.stream import BagStream, TopicMessages
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.parameters import ParameterError, Params, validate
from clutch_sim.model.plant import Sample
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC, read_joint_commands
from clutch_sim.run.recording_names import (
    COMMAND_DROPPED_ACTION,
    COMMAND_REJECTED_ACTION,
    EVENTS_TOPIC,
    METADATA_PARAMETERS,
    METADATA_RUN,
    METADATA_SCENARIO,
    METADATA_STATISTICS,
    PLANT_STOPPED_ACTION,
    RUN_TIME_OFFSET_NS,
    SENSOR_STUCK_ACTION,
    impairment_roles,
    run_topic_names,
    state_roles,
)
from clutch_sim.run.session import Event
from clutch_sim.run.signals import (
    BOOL_TOPICS,
    FLOAT_TOPICS,
    KELVIN_AT_ZERO_CELSIUS,
    actuator_role,
    actuator_signals,
    signal_names,
    spring_roles,
)
from clutch_sim.sim_time import to_s

DEFAULT_NAMESPACE = "/clutch"
DEFAULT_NODE = "clutch_sim"
JOINT_STATES = "joint_states"


@dataclass
class RecordedTick:
    """`signals` as in clutch_sim.run.signals; empty when a state topic is missing at this
    instant (a recording cut short by a kill)."""

    time_ns: int
    # In arrival order: (name, value) of a Float64 command, (JOINT_COMMANDS_TOPIC, its
    # JointCommands as read) of a joint_commands message.
    commands: list[tuple[str, object]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    signals: dict[str, float] = field(default_factory=dict)
    rejected: list[str] = field(default_factory=list)  # names of the commands rejected


@dataclass
class TickBlock:
    """Successive ticks of a run. `signals`: name -> one float64 per tick (booleans 0/1),
    meaningful where `complete` (every recorded state topic has the tick's message); the
    inputs of the ticks that took any, by index into the block."""

    time_ns: np.ndarray  # int64, simulated
    signals: dict[str, np.ndarray]
    complete: np.ndarray  # bool
    commands: dict[int, list[tuple[str, object]]] = field(default_factory=dict)
    events: dict[int, list[Event]] = field(default_factory=dict)
    rejected: dict[int, list[str]] = field(default_factory=dict)
    # By tick: the impairments whose links dropped a command (command_dropped events), and
    # those whose sensor or command value stuck (sensor_stuck events).
    dropped_commands: dict[int, list[str]] = field(default_factory=dict)
    sensors_stuck: dict[int, list[str]] = field(default_factory=dict)
    published: PublishedStates | None = None  # an impaired run's, as published

    def __len__(self) -> int:
        return len(self.time_ns)

    @property
    def time_s(self) -> np.ndarray:
        return self.time_ns * 1e-9

    def tick(self, index: int) -> RecordedTick:
        signals = ({name: float(values[index]) for name, values in self.signals.items()}
                   if self.complete[index] else {})
        return RecordedTick(int(self.time_ns[index]), self.commands.get(index, []),
                            self.events.get(index, []), signals, self.rejected.get(index, []))


@dataclass
class RecordedRun:
    stream: BagStream
    params: Params
    info: dict[str, str]
    scenario_document: dict | None
    statistics: dict[str, str]
    topic_names: dict[str, str]
    missing_topics: list[str] = field(default_factory=list)  # state topics not in the bag

    @property
    def bag_dir(self) -> Path:
        return self.stream.bag_dir

    @property
    def time_offset_ns(self) -> int:
        """What the run added to the simulated time to log and stamp its messages."""
        return int(self.info.get(RUN_TIME_OFFSET_NS, "0"))

    @property
    def span_s(self) -> tuple[float, float]:
        """The simulated times of the bag's first and last message, from its summary."""
        return (to_s(self.stream.start_ns - self.time_offset_ns),
                to_s(self.stream.end_ns - self.time_offset_ns))

    def blocks(self, progress: Callable[[float], None] | None = None) -> Iterator[TickBlock]:
        """The run's ticks in order, block by block. `progress(simulated_s)` is told how far
        the reading has got."""
        reader = _BlockReader(self)
        on_chunk = None if progress is None else (
            lambda log_ns: progress(to_s(log_ns - self.time_offset_ns)))
        for batch in self.stream.batches(reader.topics, progress=on_chunk):
            block = reader.block(batch)
            if len(block):
                yield block

    def messages(self, topic: str) -> Iterator[tuple[int, object]]:
        """(log_time_ns, decoded message) of one topic, streamed: for the few messages of
        the topics the blocks do not carry (diagnostics)."""
        if topic not in self.stream.topics:
            return
        for batch in self.stream.batches([topic]):
            messages = batch[topic]
            for time_ns, payload in zip(messages.log_time_ns.tolist(), messages.payloads,
                                        strict=True):
                yield time_ns, self.stream.decode(topic, payload)

    def topic_names_for(self, params: Params) -> dict[str, str]:
        """The run's topic names by role, with those other parameters add (another
        impairment's truth), for a re-simulation recorded with them."""
        return {**recorded_topic_names(self.info.get("namespace", DEFAULT_NAMESPACE),
                                       self.info.get("node", DEFAULT_NODE), params),
                **self.topic_names}

    @property
    def ticks(self) -> list[RecordedTick]:
        """Every tick as a RecordedTick: the whole run in memory, for short runs (tests)."""
        return [block.tick(i) for block in self.blocks() for i in range(len(block))]

    def samples(self) -> list[Sample]:
        """The recorded states of a single-clutch run as Samples (whole run in memory)."""
        heat = HeatTrack(self.params)
        samples = []
        for block in self.blocks():
            values, time_s = block.signals, block.time_s
            temperature_k = values["temperature_c"] + KELVIN_AT_ZERO_CELSIUS
            heats = heat.add(block.time_ns, values["power"], temperature_k, block.complete)
            for i in np.flatnonzero(block.complete).tolist():
                samples.append(Sample(
                    time_s=float(time_s[i]), base_angle_rad=float(values["base_angle"][i]),
                    follower_angle_rad=float(values["follower_angle"][i]),
                    base_speed_rad_s=float(values["base_speed"][i]),
                    follower_speed_rad_s=float(values["follower_speed"][i]),
                    temperature_k=float(temperature_k[i]), heat_j=float(heats[i]),
                    **{f: float(values[t][i]) for t, f in FLOAT_TOPICS.items()},
                    **{f: bool(values[t][i]) for t, f in BOOL_TOPICS.items()}))
        return samples

    @property
    def rejected_commands(self) -> dict[str, int]:
        """Rejected commands (non-finite or beyond their limits) per command name."""
        counts: dict[str, int] = {}
        for block in self.blocks():
            count_rejected(block, counts)
        return counts


def count_rejected(block: TickBlock, counts: dict[str, int]) -> None:
    """Add a block's rejected commands to `counts` (command name -> rejections)."""
    for names in block.rejected.values():
        for name in names:
            counts[name] = counts.get(name, 0) + 1


class HeatTrack:
    """A clutch's heat, which is not published: for an insulated clutch the thermal mass
    times the temperature rise (exact), else the recorded dissipated power integrated over
    time (trapezoidal rule) from one recorded instant to the next, J."""

    def __init__(self, params):
        self._insulated = params["thermal.ambient_conductance"] == 0.0
        self._capacity_j_k = params["thermal.mass"]
        self._initial_k = params["thermal.initial_temperature"]
        self._heat_j = 0.0
        self._previous: tuple[int, float] | None = None  # time (ns) and power (W)

    def add(self, time_ns: np.ndarray, power_w: np.ndarray, temperature_k: np.ndarray,
            recorded: np.ndarray) -> np.ndarray:
        """The heat at each of a block's ticks (meaningful where `recorded`)."""
        heat_j = np.zeros(len(time_ns))
        at = np.flatnonzero(recorded)
        if not len(at):
            return heat_j
        if self._insulated:
            heat_j[at] = self._capacity_j_k * (temperature_k[at] - self._initial_k)
            return heat_j
        times, powers = time_ns[at], power_w[at]
        if self._previous is not None:
            times = np.concatenate(([self._previous[0]], times))
            powers = np.concatenate(([self._previous[1]], powers))
        steps_j = 0.5 * (powers[1:] + powers[:-1]) * ((times[1:] - times[:-1]) * 1e-9)
        running_j = self._heat_j + np.cumsum(steps_j)
        heat_j[at] = running_j if self._previous is not None else np.concatenate(
            ([self._heat_j], running_j))
        self._heat_j = float(heat_j[at[-1]])
        self._previous = (int(time_ns[at[-1]]), float(power_w[at[-1]]))
        return heat_j


def load_run(bag_dir: str | Path, *, need_parameters: str = "") -> RecordedRun:
    """Open a recorded run (its metadata; the ticks are streamed by `blocks`).

    A bag clutch_sim did not record (a `ros2 bag record` of its topics) is read with the
    default parameters from the topics it has (`missing_topics` names the others), unless
    `need_parameters` says what needs the recorded ones: then it is refused."""
    stream = BagStream(bag_dir)
    if METADATA_PARAMETERS not in stream.metadata:
        if need_parameters:
            raise BagError(f"bag {bag_dir}: no '{METADATA_PARAMETERS}' metadata record (not "
                           f"recorded by clutch_sim, e.g. a 'ros2 bag record'): "
                           f"{need_parameters} needs the run's parameters")
        return _foreign_run(stream)
    if METADATA_RUN not in stream.metadata:
        raise BagError(f"bag {bag_dir}: no '{METADATA_RUN}' metadata record: not a "
                       "clutch_sim run")
    try:
        params = validate({k: json.loads(v)
                           for k, v in stream.metadata[METADATA_PARAMETERS].items()})
    except (ParameterError, ValueError) as error:
        raise BagError(f"bag {bag_dir}: its recorded parameters are unusable ({error})") from None
    info = stream.metadata[METADATA_RUN]
    scenario_text = stream.metadata.get(METADATA_SCENARIO, {}).get("yaml")
    namespace = info.get("namespace", DEFAULT_NAMESPACE)
    names = recorded_topic_names(namespace, info.get("node", DEFAULT_NODE), params)
    joint_commands = f"{namespace.rstrip('/')}/{JOINT_COMMANDS_TOPIC}"
    if stream.message_counts.get(joint_commands):  # a node run that took ros2_control commands
        names[JOINT_COMMANDS_TOPIC] = joint_commands
    return RecordedRun(stream, params, info,
                       yaml.safe_load(scenario_text) if scenario_text else None,
                       stream.metadata.get(METADATA_STATISTICS, {}), names,
                       _missing(stream, names, params))


def recorded_topic_names(namespace: str, node_name: str, params: Params) -> dict[str, str]:
    """run_topic_names with an impaired run's own topics (impairment_roles), as a run
    records them."""
    node_path = f"{namespace.rstrip('/')}/{node_name}/"
    return {**run_topic_names(namespace, node_name, params),
            **{role: node_path + role for role in impairment_roles(params)}}


def _foreign_run(stream: BagStream) -> RecordedRun:
    """A bag of a single clutch's topics recorded by another tool: the default parameters,
    the namespace of its joint_states topic."""
    params = validate({})
    joint_states = sorted(t for t in stream.topics if t.rsplit("/", 1)[-1] == JOINT_STATES)
    if not joint_states:
        raise BagError(f"bag {stream.bag_dir}: no joint_states topic and no clutch_sim "
                       f"metadata: nothing to review (topics: {' '.join(sorted(stream.topics))})")
    namespace = joint_states[0].rsplit("/", 1)[0] or "/"
    names = run_topic_names(namespace, DEFAULT_NODE, params)
    info = {"namespace": namespace, "source": "recorded by another tool", "mode": "unknown"}
    return RecordedRun(stream, params, info, None, {}, names, _missing(stream, names, params))


def _missing(stream: BagStream, names: dict[str, str], params: Params) -> list[str]:
    return [names[role] for role in state_roles(params) if names[role] not in stream.topics]


class _BlockReader:
    """Turns the bag's batches into TickBlocks, one each (`block(batch)`)."""

    def __init__(self, run: RecordedRun):
        self._run = run
        self._params = run.params
        names = run.topic_names
        self._roles = {names[role]: role for role in state_roles(self._params)
                       if names[role] in run.stream.topics}
        self._commands = {names[name]: name for name in command_defaults(self._params)}
        self._joint_commands = names.get(JOINT_COMMANDS_TOPIC, "")
        self._events = names[EVENTS_TOPIC]
        self._exact = (ExactStates(self._params, names, run.stream.topics)
                       if self._params.impairments else None)
        impaired = self._exact.topics if self._exact else []
        # Every message of a tick has its log time: a dropped state leaves the others.
        self._tick_topics = [*self._roles, self._events, *impaired]
        self.topics = [*self._roles, *self._commands, self._events, *impaired] + (
            [self._joint_commands] if self._joint_commands else [])
        self._signal_names = signal_names(self._params)

    def block(self, batch: dict[str, TopicMessages]) -> TickBlock:
        offset_ns = self._run.time_offset_ns
        log_ticks = np.unique(np.concatenate(
            [np.zeros(0, np.int64)] + [batch[t].log_time_ns for t in self._tick_topics
                                       if t in batch]))
        columns, present = {}, {}
        for topic, role in self._roles.items():
            present[role], columns[role] = _at_ticks(log_ticks, batch.get(topic),
                                                     self._columns(topic, batch))
        block = TickBlock(log_ticks - offset_ns, {}, np.ones(len(log_ticks), bool))
        self._add_inputs(block, batch, log_ticks)
        if self._exact is None:
            for here in present.values():
                block.complete &= here
        else:
            block.published = self._published(batch, log_ticks, present, columns)
            copies = {role: _at_ticks(log_ticks, batch[topic], self._columns(topic, batch))
                      for topic, role in self._exact.copies.items() if topic in batch}
            columns, block.complete = self._exact.exact(block.published, copies,
                                                        len(log_ticks))
        block.signals = self._signals(columns, len(log_ticks))
        return block

    def _published(self, batch, log_ticks: np.ndarray, present: dict[str, np.ndarray],
                   columns: dict[str, dict[str, np.ndarray]]) -> PublishedStates:
        """What the ticks published (ExactStates joins the exact values to it)."""
        stamps = {}
        for topic, role in self._roles.items():
            messages = batch.get(topic)
            if messages is not None and self._run.stream.topics[topic] in STAMPED_TYPES:
                stamps[role] = np.full(len(log_ticks), -1, np.int64)
                index, on_tick = _positions(log_ticks, messages.log_time_ns)
                stamps[role][index[on_tick]] = header_stamps_ns(
                    messages.rows, messages.payloads)[on_tick]
        truth = {}
        for topic, (name, _, _) in self._exact.truth.items():
            truth[name] = _at_ticks(log_ticks, batch.get(topic), self._columns(topic, batch)
                                    )[1].get("data", np.full(len(log_ticks), np.nan))
        dropped = {}
        messages = batch.get(self._exact.dropped_topic)
        if messages is not None:
            ticks = _tick_indices(log_ticks, messages.log_time_ns, self._run)
            dropped = dict(zip(ticks, messages.payloads, strict=True))
        return PublishedStates(present, columns, stamps, truth, dropped)

    def _columns(self, topic: str, batch) -> dict[str, np.ndarray]:
        messages = batch.get(topic)
        if messages is None:
            return {}
        type_name = self._run.stream.topics[topic]
        if messages.rows is not None and decodes(type_name):
            columns = decode_columns(type_name, messages.rows)
            if columns is not None:
                return columns
        return _decoded_columns([self._run.stream.decode(topic, p) for p in messages.payloads])

    def _signals(self, columns: dict[str, dict], ticks: int) -> dict[str, np.ndarray]:
        """The signals by clutch_sim.run.signals' names; a topic not in the bag gives NaN
        (0 for a boolean)."""
        params = self._params
        joints = columns.get(JOINT_STATES, {})

        def column(role: str, name: str, missing: float = np.nan) -> np.ndarray:
            source = columns.get(role, {})
            return source.get(name, np.full(ticks, missing))

        signals = {}
        if params.driveline is None:
            for side in ("base", "follower"):
                joint = params[f"joints.{side}_name"]
                signals[f"{side}_angle"] = joints.get(f"position.{joint}", np.full(ticks, np.nan))
                signals[f"{side}_speed"] = joints.get(f"velocity.{joint}", np.full(ticks, np.nan))
            prefixes = [""]
        else:
            for shaft in params.driveline.shafts:
                for what, field_name in (("angle", "position"), ("speed", "velocity"),
                                         ("effort", "effort")):
                    signals[f"{shaft.name}.{what}"] = joints.get(f"{field_name}.{shaft.name}",
                                                                 np.full(ticks, np.nan))
            prefixes = [f"{clutch.name}/" for clutch in params.driveline.clutches]
            for role in spring_roles(params.driveline):
                signals[role] = column(role, "data")
        for prefix in prefixes:
            signals[prefix + "temperature_c"] = column(prefix + "temperature", "temperature")
            for topic in FLOAT_TOPICS:
                signals[prefix + topic] = column(prefix + topic, "data")
            for topic in BOOL_TOPICS:
                signals[prefix + topic] = column(prefix + topic, "data", 0.0)
        for prefix, clutch in clutch_prefixes(params):
            for signal in actuator_signals(clutch):
                signals[prefix + signal] = column(actuator_role(prefix, signal), "data")
        return {name: signals[name] for name in self._signal_names}

    def _add_inputs(self, block: TickBlock, batch, log_ticks: np.ndarray) -> None:
        """The commands (in arrival order) and the events of the block's ticks."""
        arrivals = []  # (file order, tick index, name, payload)
        for topic, name in self._commands.items():
            messages = batch.get(topic)
            if messages is not None:
                values = self._columns(topic, batch)["data"]
                ticks = _tick_indices(log_ticks, messages.log_time_ns, self._run)
                arrivals += zip(messages.order.tolist(), ticks, [name] * len(ticks),
                                values.tolist(), strict=True)
        messages = batch.get(self._joint_commands)
        if messages is not None:
            ticks = _tick_indices(log_ticks, messages.log_time_ns, self._run)
            for order, tick, payload in zip(messages.order.tolist(), ticks, messages.payloads,
                                            strict=True):
                joints = self._run.stream.decode(self._joint_commands, payload)
                arrivals.append((order, tick, JOINT_COMMANDS_TOPIC, read_joint_commands(
                    self._params, joints.name, joints.position, joints.velocity,
                    joints.effort)))
        for _, tick, name, payload in sorted(arrivals, key=lambda arrival: arrival[0]):
            block.commands.setdefault(tick, []).append((name, payload))
        messages = batch.get(self._events)
        if messages is None:
            return
        ticks = _tick_indices(log_ticks, messages.log_time_ns, self._run)
        for tick, payload in zip(ticks, messages.payloads, strict=True):
            event = json.loads(self._run.stream.decode(self._events, payload).data)
            if event["action"] == COMMAND_DROPPED_ACTION:
                # Not a request: the commands are recorded as applied, after their links.
                block.dropped_commands.setdefault(tick, []).append(event["impairment"])
                continue
            if event["action"] == SENSOR_STUCK_ACTION:
                block.sensors_stuck.setdefault(tick, []).append(event["impairment"])
                continue
            if event["action"] == PLANT_STOPPED_ACTION:
                continue  # what the plant did: re-simulation does it too
            if event["action"] == COMMAND_REJECTED_ACTION:
                block.rejected.setdefault(tick, []).append(event["command"])
                continue  # a rejected command changed nothing
            block.events.setdefault(tick, []).append(
                Event(event["action"], event.get("changes", {}), event.get("clutch", "")))


def _at_ticks(log_ticks: np.ndarray, messages: TopicMessages | None,
              columns: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Which ticks have a message of the topic, and its columns at the ticks (NaN where
    none; of several at one tick, the last)."""
    here = np.zeros(len(log_ticks), bool)
    at_ticks = {name: np.full(len(log_ticks), np.nan) for name in columns}
    if messages is None or not len(log_ticks):
        return here, at_ticks
    index, on_tick = _positions(log_ticks, messages.log_time_ns)
    here[index[on_tick]] = True
    for name, values in columns.items():
        at_ticks[name][index[on_tick]] = values[on_tick]
    return here, at_ticks


def _positions(log_ticks: np.ndarray, log_time_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tick index of each log time (of some tick, `log_ticks` not empty), and whether
    it is that tick's."""
    index = np.minimum(np.searchsorted(log_ticks, log_time_ns), len(log_ticks) - 1)
    return index, log_ticks[index] == log_time_ns


def _tick_indices(log_ticks: np.ndarray, log_time_ns: np.ndarray, run: RecordedRun) -> list[int]:
    """The tick index of each input's log time; an input between ticks is a broken bag."""
    index = np.minimum(np.searchsorted(log_ticks, log_time_ns), max(len(log_ticks) - 1, 0))
    off_tick = (log_ticks[index] != log_time_ns) if len(log_ticks) else np.ones(
        len(log_time_ns), bool)
    if off_tick.any():
        time_ns = int(log_time_ns[np.argmax(off_tick)]) - run.time_offset_ns
        raise BagError(f"bag {run.bag_dir}: an input recorded at {time_ns} ns has no "
                       "published state at that time")
    return index.tolist()


def _decoded_columns(messages: list) -> dict[str, np.ndarray]:
    """Columns (as clutch_sim.bag.columns names them) of messages decoded one by one: for
    a layout the column decoder does not read (another CDR flavour)."""
    rows: list[dict[str, float]] = []
    for message in messages:
        if hasattr(message, "name"):  # JointState
            row = {}
            for field_name in ("position", "velocity", "effort"):
                row.update({f"{field_name}.{joint}": value for joint, value in
                            zip(message.name, getattr(message, field_name), strict=False)})
        elif hasattr(message, "temperature"):
            row = {"temperature": message.temperature, "variance": message.variance}
        else:
            row = {"data": float(message.data)}
        rows.append(row)
    names = dict.fromkeys(name for row in rows for name in row)
    return {name: np.array([row.get(name, np.nan) for row in rows]) for name in names}
