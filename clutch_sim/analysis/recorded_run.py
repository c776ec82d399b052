"""A recorded run read back from its bag: parameters, scenario, and every tick with the
commands and events it applied and the state it published."""

import json
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from clutch_sim.bag import BagError
from clutch_sim.bag.reader import RecordedBag, read_bag
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.parameters import ParameterError, Params, validate
from clutch_sim.model.driveline import ClutchSample, DrivelineSample, ShaftSample
from clutch_sim.model.plant import Sample
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC, read_joint_commands
from clutch_sim.run.recording_names import (
    COMMAND_REJECTED_ACTION,
    EVENTS_TOPIC,
    METADATA_PARAMETERS,
    METADATA_RUN,
    METADATA_SCENARIO,
    METADATA_STATISTICS,
    PLANT_STOPPED_ACTION,
    RUN_TIME_OFFSET_NS,
    run_topic_names,
    state_roles,
)
from clutch_sim.run.session import Event
from clutch_sim.run.signals import (
    BOOL_TOPICS,
    CLUTCH_SIGNALS,
    FLOAT_TOPICS,
    KELVIN_AT_ZERO_CELSIUS,
    actuator_role,
    actuator_signals,
)
from clutch_sim.sim_time import to_s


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
class RecordedRun:
    bag: RecordedBag
    params: Params
    info: dict[str, str]
    scenario_document: dict | None
    statistics: dict[str, str]
    topic_names: dict[str, str]
    ticks: list[RecordedTick]

    @property
    def time_offset_ns(self) -> int:
        """What the run added to the simulated time to log and stamp its messages."""
        return int(self.info.get(RUN_TIME_OFFSET_NS, "0"))

    def samples(self) -> list[Sample]:
        """The recorded states of a single-clutch run as Samples (heat: see _HeatTrack)."""
        heat = _HeatTrack(self.params)
        samples = []
        for tick in self.ticks:
            if not tick.signals:
                continue
            values = tick.signals
            temperature_k = values["temperature_c"] + KELVIN_AT_ZERO_CELSIUS
            samples.append(Sample(
                time_s=to_s(tick.time_ns), base_angle_rad=values["base_angle"],
                follower_angle_rad=values["follower_angle"],
                base_speed_rad_s=values["base_speed"],
                follower_speed_rad_s=values["follower_speed"],
                temperature_k=temperature_k,
                heat_j=heat.add(tick.time_ns, values["power"], temperature_k),
                **{f: values[t] for t, f in FLOAT_TOPICS.items()},
                **{f: bool(values[t]) for t, f in BOOL_TOPICS.items()}))
        return samples

    def driveline_samples(self) -> list[DrivelineSample]:
        """The recorded states of a driveline run, shafts and clutches as listed."""
        driveline = self.params.driveline
        heats = [_HeatTrack(clutch.params) for clutch in driveline.clutches]
        samples = []
        for tick in self.ticks:
            if not tick.signals:
                continue
            values = tick.signals
            shafts = tuple(ShaftSample(values[f"{s.name}.angle"], values[f"{s.name}.speed"],
                                       values[f"{s.name}.effort"]) for s in driveline.shafts)
            clutches = []
            for clutch, heat in zip(driveline.clutches, heats, strict=True):
                own = {name: values[f"{clutch.name}/{name}"] for name in CLUTCH_SIGNALS}
                temperature_k = own["temperature_c"] + KELVIN_AT_ZERO_CELSIUS
                clutches.append(ClutchSample(
                    temperature_k=temperature_k,
                    heat_j=heat.add(tick.time_ns, own["power"], temperature_k),
                    **{f: own[t] for t, f in FLOAT_TOPICS.items()},
                    **{f: bool(own[t]) for t, f in BOOL_TOPICS.items()}))
            samples.append(DrivelineSample(to_s(tick.time_ns), shafts, tuple(clutches)))
        return samples

    @property
    def rejected_commands(self) -> dict[str, int]:
        """Rejected commands (non-finite or beyond their limits) per command name."""
        counts: dict[str, int] = {}
        for tick in self.ticks:
            for name in tick.rejected:
                counts[name] = counts.get(name, 0) + 1
        return counts


class _HeatTrack:
    """A clutch's heat, which is not published: for an insulated clutch the thermal mass
    times the temperature rise (exact), else the recorded dissipated power integrated over
    time (trapezoidal rule), J."""

    def __init__(self, params):
        self._insulated = params["thermal.ambient_conductance"] == 0.0
        self._capacity_j_k = params["thermal.mass"]
        self._initial_k = params["thermal.initial_temperature"]
        self._heat_j = 0.0
        self._previous: tuple[int, float] | None = None

    def add(self, time_ns: int, power_w: float, temperature_k: float) -> float:
        """The heat at the next recorded instant."""
        if self._previous is not None:
            dt_s = to_s(time_ns - self._previous[0])
            self._heat_j += 0.5 * (self._previous[1] + power_w) * dt_s
        self._previous = (time_ns, power_w)
        if self._insulated:
            self._heat_j = self._capacity_j_k * (temperature_k - self._initial_k)
        return self._heat_j


def load_run(bag_dir: str | Path) -> RecordedRun:
    """Read a bag written by clutch_sim (node, simulate or resimulate)."""
    bag = read_bag(bag_dir)
    for name in (METADATA_PARAMETERS, METADATA_RUN):
        if name not in bag.metadata:
            raise BagError(f"bag {bag_dir}: no '{name}' metadata record: not a clutch_sim run")
    try:
        params = validate({k: json.loads(v) for k, v in bag.metadata[METADATA_PARAMETERS].items()})
    except (ParameterError, ValueError) as error:
        raise BagError(f"bag {bag_dir}: its recorded parameters are unusable ({error})") from None
    info = bag.metadata[METADATA_RUN]
    scenario_text = bag.metadata.get(METADATA_SCENARIO, {}).get("yaml")
    namespace = info.get("namespace", "/clutch")
    names = run_topic_names(namespace, info.get("node", "clutch_sim"), params)
    joint_commands = f"{namespace.rstrip('/')}/{JOINT_COMMANDS_TOPIC}"
    if bag.messages(joint_commands):  # a node run that took ros2_control commands
        names[JOINT_COMMANDS_TOPIC] = joint_commands
    run = RecordedRun(bag, params, info, yaml.safe_load(scenario_text) if scenario_text else None,
                      bag.metadata.get(METADATA_STATISTICS, {}), names, [])
    run.ticks = _ticks(bag, names, params, run.time_offset_ns)
    return run


def _ticks(bag: RecordedBag, names: dict[str, str], params: Params,
           offset_ns: int) -> list[RecordedTick]:
    """One RecordedTick per recorded joint_states message (every tick publishes one), at
    its simulated time: the log time less the run's offset, in integers."""

    def time_ns(recorded) -> int:  # a message's simulated time
        return recorded.log_time_ns - offset_ns

    ticks = {time_ns(m): RecordedTick(time_ns(m)) for m in bag.messages(names["joint_states"])}
    arrivals = [(recorded, name, recorded.message.data) for name in command_defaults(params)
                for recorded in bag.messages(names[name])]
    arrivals += [(recorded, JOINT_COMMANDS_TOPIC, read_joint_commands(
                      params, recorded.message.name, recorded.message.position,
                      recorded.message.velocity, recorded.message.effort))
                 for recorded in bag.messages(names.get(JOINT_COMMANDS_TOPIC, ""))]
    for recorded, topic, payload in sorted(arrivals, key=lambda arrival: arrival[0].index):
        _tick_at(ticks, time_ns(recorded)).commands.append((topic, payload))
    for recorded in bag.messages(names[EVENTS_TOPIC]):
        payload = json.loads(recorded.message.data)
        if payload["action"] == PLANT_STOPPED_ACTION:
            continue  # what the plant did, not a request: re-simulation stops by itself
        if payload["action"] == COMMAND_REJECTED_ACTION:
            _tick_at(ticks, time_ns(recorded)).rejected.append(payload["command"])
            continue  # a rejected command changed nothing
        _tick_at(ticks, time_ns(recorded)).events.append(
            Event(payload["action"], payload.get("changes", {}), payload.get("clutch", "")))
    roles = state_roles(params)
    states = {role: {time_ns(m): m.message for m in bag.messages(names[role])}
              for role in roles}
    for tick_ns, tick in ticks.items():
        messages = {role: states[role].get(tick_ns) for role in roles}
        if all(message is not None for message in messages.values()):
            tick.signals = (_signals(messages, params) if params.driveline is None
                            else _driveline_signals(messages, params))
            tick.signals.update(_actuator_signals(messages, params))
    return [ticks[t] for t in sorted(ticks)]


def _tick_at(ticks: dict[int, RecordedTick], time_ns: int) -> RecordedTick:
    if time_ns not in ticks:
        raise BagError(f"an input recorded at {time_ns} ns has no published state at that time")
    return ticks[time_ns]


def _driveline_signals(messages: dict, params: Params) -> dict[str, float]:
    """A driveline's signals (clutch_sim.run.signals' names); joints read by name."""
    joints = messages["joint_states"]
    by_name = {name: i for i, name in enumerate(joints.name)}
    values = {}
    for shaft in params.driveline.shafts:
        i = by_name[shaft.name]
        values.update({f"{shaft.name}.angle": joints.position[i],
                       f"{shaft.name}.speed": joints.velocity[i],
                       f"{shaft.name}.effort": joints.effort[i]})
    for clutch in params.driveline.clutches:
        values.update(_clutch_signals(messages, f"{clutch.name}/"))
    return values


def _actuator_signals(messages: dict, params: Params) -> dict[str, float]:
    """Every clutch's actuator model signals (clutch_sim.run.signals' names)."""
    return {prefix + signal: messages[actuator_role(prefix, signal)].data
            for prefix, clutch in clutch_prefixes(params) for signal in actuator_signals(clutch)}


def _clutch_signals(messages: dict, prefix: str = "") -> dict[str, float]:
    """One clutch's signals from the messages of its topics (`prefix`: a driveline
    clutch's `<name>/`)."""
    values = {prefix + "temperature_c": messages[prefix + "temperature"].temperature}
    values.update({prefix + topic: messages[prefix + topic].data for topic in FLOAT_TOPICS})
    values.update({prefix + topic: float(messages[prefix + topic].data)
                   for topic in BOOL_TOPICS})
    return values


def _signals(messages: dict, params: Params) -> dict[str, float]:
    """The single clutch's signals; joints read by name."""
    joints = messages["joint_states"]
    by_name = {name: i for i, name in enumerate(joints.name)}
    base, follower = by_name[params["joints.base_name"]], by_name[params["joints.follower_name"]]
    return {"base_angle": joints.position[base], "follower_angle": joints.position[follower],
            "base_speed": joints.velocity[base], "follower_speed": joints.velocity[follower],
            **_clutch_signals(messages)}
