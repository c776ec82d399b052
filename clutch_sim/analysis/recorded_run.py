"""A recorded run read back from its bag: parameters, scenario, and every tick with the
commands and events it applied and the state it published."""

import json
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from clutch_sim.bag import BagError
from clutch_sim.bag.reader import RecordedBag, read_bag
from clutch_sim.config.parameters import ParameterError, Params, validate
from clutch_sim.model.plant import Sample
from clutch_sim.run.commands import COMMAND_NAMES
from clutch_sim.run.recording_names import (
    COMMAND_REJECTED_ACTION,
    EVENTS_TOPIC,
    METADATA_PARAMETERS,
    METADATA_RUN,
    METADATA_SCENARIO,
    METADATA_STATISTICS,
    PLANT_STOPPED_ACTION,
    STATE_TOPICS,
    run_topic_names,
)
from clutch_sim.run.session import Event
from clutch_sim.run.signals import BOOL_TOPICS, FLOAT_TOPICS, KELVIN_AT_ZERO_CELSIUS
from clutch_sim.sim_time import to_s


@dataclass
class RecordedTick:
    """`signals` as in clutch_sim.run.signals; empty when a state topic is missing at this
    instant (a recording cut short by a kill)."""

    time_ns: int
    commands: list[tuple[str, float]] = field(default_factory=list)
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

    def samples(self) -> list[Sample]:
        """The recorded states as Samples. Heat is not published: for an insulated clutch it
        is the thermal mass times the temperature rise (exact), else the recorded dissipated
        power integrated over time (trapezoidal rule), J."""
        insulated = self.params["thermal.ambient_conductance"] == 0.0
        capacity_j_k = self.params["thermal.mass"]
        samples, heat_j, previous = [], 0.0, None
        for tick in self.ticks:
            if not tick.signals:
                continue
            values = tick.signals
            if previous is not None:
                dt_s = to_s(tick.time_ns - previous[0])
                heat_j += 0.5 * (previous[1] + values["power"]) * dt_s
            previous = (tick.time_ns, values["power"])
            temperature_k = values["temperature_c"] + KELVIN_AT_ZERO_CELSIUS
            if insulated:
                heat_j = capacity_j_k * (temperature_k - self.params["thermal.initial_temperature"])
            samples.append(Sample(
                time_s=to_s(tick.time_ns), base_angle_rad=values["base_angle"],
                follower_angle_rad=values["follower_angle"],
                base_speed_rad_s=values["base_speed"],
                follower_speed_rad_s=values["follower_speed"],
                temperature_k=temperature_k, heat_j=heat_j,
                **{f: values[t] for t, f in FLOAT_TOPICS.items()},
                **{f: bool(values[t]) for t, f in BOOL_TOPICS.items()}))
        return samples

    @property
    def rejected_commands(self) -> dict[str, int]:
        """Rejected commands (non-finite or beyond their limits) per command name."""
        counts: dict[str, int] = {}
        for tick in self.ticks:
            for name in tick.rejected:
                counts[name] = counts.get(name, 0) + 1
        return counts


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
    names = run_topic_names(info.get("namespace", "/clutch"), info.get("node", "clutch_sim"))
    return RecordedRun(bag, params, info, yaml.safe_load(scenario_text) if scenario_text else None,
                       bag.metadata.get(METADATA_STATISTICS, {}), names, _ticks(bag, names))


def _ticks(bag: RecordedBag, names: dict[str, str]) -> list[RecordedTick]:
    """One RecordedTick per recorded joint_states message (every tick publishes one)."""
    ticks = {m.log_time_ns: RecordedTick(m.log_time_ns)
             for m in bag.messages(names["joint_states"])}
    for name in COMMAND_NAMES:
        for recorded in bag.messages(names[name]):
            _tick_at(ticks, recorded.log_time_ns).commands.append((name, recorded.message.data))
    for recorded in bag.messages(names[EVENTS_TOPIC]):
        payload = json.loads(recorded.message.data)
        if payload["action"] == PLANT_STOPPED_ACTION:
            continue  # what the plant did, not a request: re-simulation stops by itself
        if payload["action"] == COMMAND_REJECTED_ACTION:
            _tick_at(ticks, recorded.log_time_ns).rejected.append(payload["command"])
            continue  # a rejected command changed nothing
        _tick_at(ticks, recorded.log_time_ns).events.append(
            Event(payload["action"], payload.get("changes", {})))
    states = {role: {m.log_time_ns: m.message for m in bag.messages(names[role])}
              for role in STATE_TOPICS}
    for time_ns, tick in ticks.items():
        messages = {role: states[role].get(time_ns) for role in STATE_TOPICS}
        if all(message is not None for message in messages.values()):
            tick.signals = _signals(messages)
    return [ticks[t] for t in sorted(ticks)]


def _tick_at(ticks: dict[int, RecordedTick], time_ns: int) -> RecordedTick:
    if time_ns not in ticks:
        raise BagError(f"an input recorded at {time_ns} ns has no published state at that time")
    return ticks[time_ns]


def _signals(messages: dict) -> dict[str, float]:
    joints = messages["joint_states"]
    values = {"base_angle": joints.position[0], "follower_angle": joints.position[1],
              "base_speed": joints.velocity[0], "follower_speed": joints.velocity[1],
              "temperature_c": messages["temperature"].temperature}
    values.update({topic: messages[topic].data for topic in FLOAT_TOPICS})
    values.update({topic: float(messages[topic].data) for topic in BOOL_TOPICS})
    return values
