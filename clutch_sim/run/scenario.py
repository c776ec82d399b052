"""Scenario files: a duration, optional initial state, input signals and events, and the
parameters file they are written for.

An input is a profile of [time, value] points, linear in between and held before the first
and after the last point, or a generator: a sine or a step from a start time. Input names
are the plant's to check (check_inputs): a parse does not know which plant will run it.
Events fire at the first publish instant at or after their time. `params:` names the
parameters file the scenario needs, relative to the scenario file; a run uses it unless it
is given another.

A run may have at most MAX_PUBLISH_PERIODS publish periods (check_duration).
"""

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.params_file import read_yaml
from clutch_sim.run.commands import command_limits, command_refusal, command_refusals

EVENT_ACTIONS = ("trigger_fault", "reset_fault", "reset")
INITIAL_KEYS = {"base_speed": "initial.base_speed", "follower_speed": "initial.follower_speed",
                "locked": "initial.locked"}
# Each generator's keys and their defaults: a bare {sine: {}} is a unit sine from t = 0.
SINE_KEYS = {"amplitude": 1.0, "frequency": 0.0, "phase": 0.0, "offset": 0.0,
             "start_time": 0.0}
STEP_KEYS = {"height": 1.0, "offset": 0.0, "start_time": 0.0}
FAULT_ACTIONS = ("trigger_fault", "reset_fault")
# The bound on a run's length. Counted in publish periods, not seconds, because that is what
# a run costs: each period is a CSV row, a message per recorded topic and its plant steps.
# 1e7 periods is a 1 kHz run of 10000 s (2.8 h) of simulated time, which `clutch-sim
# simulate` finishes in about 7 minutes (12 with --record; measured at 25000 and 14000
# periods/s of a slipping clutch on one core), writing a CSV of about 1.1 GB or a bag of
# about 2.5 GB. Longer runs would take hours and fill a disk: split them, or publish less
# often (sim.publish_rate).
MAX_PUBLISH_PERIODS = 10_000_000


class ScenarioError(ValueError):
    """A malformed scenario; the message names the file and the offending key."""


class Profile:
    """Piecewise-linear signal through [time_s, value] points."""

    kind = "profile"

    def __init__(self, points: list[tuple[float, float]]):
        self.times_s = [t for t, _ in points]
        self.values = [v for _, v in points]

    def __call__(self, time_s: float) -> float:
        index = bisect.bisect_right(self.times_s, time_s)
        if index == 0:
            return self.values[0]
        if index == len(self.times_s):
            return self.values[-1]
        t0, t1 = self.times_s[index - 1], self.times_s[index]
        v0, v1 = self.values[index - 1], self.values[index]
        return v0 + (v1 - v0) * (time_s - t0) / (t1 - t0)

    def extremes(self) -> list[tuple[float | None, float]]:
        """The points, with their times: linear in between, it never goes beyond them."""
        return list(zip(self.times_s, self.values, strict=True))


@dataclass(frozen=True)
class Sine:
    """offset + amplitude * sin(2 pi frequency (t - start_time) + phase) from start_time on,
    the offset before (frequency in Hz, phase in rad)."""

    amplitude: float = 1.0
    frequency_hz: float = 0.0
    phase_rad: float = 0.0
    offset: float = 0.0
    start_time_s: float = 0.0
    kind = "sine"

    def __call__(self, time_s: float) -> float:
        if time_s < self.start_time_s:
            return self.offset
        angle = 2.0 * math.pi * self.frequency_hz * (time_s - self.start_time_s)
        return self.offset + self.amplitude * math.sin(angle + self.phase_rad)

    def extremes(self) -> list[tuple[float | None, float]]:
        """Its crests and the offset: a bound on what it can reach, whatever the duration."""
        return [(None, self.offset + abs(self.amplitude)),
                (None, self.offset - abs(self.amplitude)), (None, self.offset)]


@dataclass(frozen=True)
class Step:
    """offset before start_time, offset + height from it on."""

    height: float = 1.0
    offset: float = 0.0
    start_time_s: float = 0.0
    kind = "step"

    def __call__(self, time_s: float) -> float:
        return self.offset + self.height if time_s >= self.start_time_s else self.offset

    def extremes(self) -> list[tuple[float | None, float]]:
        """Its only two values."""
        return [(None, self.offset), (None, self.offset + self.height)]


Signal = Profile | Sine | Step


@dataclass(frozen=True)
class Event:
    time_s: float
    action: str


@dataclass
class Scenario:
    duration_s: float
    initial_overrides: dict[str, object] = field(default_factory=dict)
    profiles: dict[str, Signal] = field(default_factory=dict)  # every input's signal, by name
    events: list[Event] = field(default_factory=list)
    document: dict = field(default_factory=dict)  # as read, for recording
    source: str = "scenario"  # how errors name it, e.g. "scenario 'engagement.yaml'"
    params_path: Path | None = None  # the parameters file it names (None: the defaults)

    def inputs_at(self, time_s: float, defaults: Mapping[str, float]) -> dict[str, float]:
        """Every command of `defaults` (in its order) at `time_s`: the scenario's signal for
        it, or its default when the scenario has none."""
        return {name: default if (signal := self.profiles.get(name)) is None else signal(time_s)
                for name, default in defaults.items()}


def check_inputs(scenario: Scenario, command_names: Sequence[str]) -> None:
    """Refuse (ScenarioError) an input the plant has no command for: the parse could not."""
    for name in scenario.profiles:
        if name not in command_names:
            raise ScenarioError(f"{scenario.source}: inputs.{name}: not one of "
                                + ", ".join(command_names))


def check_limits(scenario: Scenario, params: Mapping[str, object]) -> None:
    """Refuse (ScenarioError) an input value the node would reject as a command. Checking
    each signal's extremes is enough: it never goes beyond them. An input without a limit
    is refused as unknown rather than let through unchecked."""
    limits = command_limits(params)
    check_inputs(scenario, list(limits))
    refusals = command_refusals(params)
    for name, signal in scenario.profiles.items():
        if name in refusals:
            raise ScenarioError(f"{scenario.source}: inputs.{name}: {refusals[name]}")
        for time_s, value in signal.extremes():
            refusal = command_refusal(name, value, limits)
            if not refusal:
                continue
            if time_s is None:
                raise ScenarioError(f"{scenario.source}: inputs.{name} ({signal.kind}) reaches "
                                    f"{value:g}, which is {refusal}")
            raise ScenarioError(f"{scenario.source}: inputs.{name} at t = {time_s:g} s: "
                                f"{value:g} is {refusal}")


def check_duration(scenario: Scenario, publish_rate_hz: float) -> None:
    """Refuse (ScenarioError) a run of more than MAX_PUBLISH_PERIODS periods."""
    periods = round(scenario.duration_s * publish_rate_hz)
    if periods > MAX_PUBLISH_PERIODS:
        raise ScenarioError(
            f"{scenario.source}: duration {scenario.duration_s:g} s is {periods:g} publish "
            f"periods at {publish_rate_hz:g} Hz, more than the {MAX_PUBLISH_PERIODS:g} a run "
            f"may have (at most {MAX_PUBLISH_PERIODS / publish_rate_hz:g} s at this rate)")


def check_effects(scenario: Scenario, params: Mapping[str, object]) -> None:
    """Refuse (ScenarioError) an input or event that cannot change anything under `params`:
    a force command of a clutch whose shift linkage mode takes the other one, a fault event
    when no clutch models a fault."""
    inert = _inert_commands(params)
    for name in scenario.profiles:
        if name in inert:
            raise ScenarioError(f"{scenario.source}: inputs.{name} has no effect: {inert[name]}")
    fault_refusal = _fault_events_refusal(params)
    for index, event in enumerate(scenario.events):
        if fault_refusal and event.action in FAULT_ACTIONS:
            raise ScenarioError(f"{scenario.source}: events[{index}] ({event.action} at "
                                f"{event.time_s:g} s) has no effect: {fault_refusal}")


def _inert_commands(params: Mapping[str, object]) -> dict[str, str]:
    """The force commands of each clutch that its geometry.shift_linkage_control ignores,
    with why: physical_signal takes the normal force, conserving_port the shift force."""
    inert = {}
    for prefix, clutch_params in clutch_prefixes(params):
        mode_name = _clutch_parameter(prefix, "geometry.shift_linkage_control")
        if clutch_params["geometry.shift_linkage_control"] == "conserving_port":
            inert[f"{prefix}normal_force"] = (
                f"{mode_name} is 'conserving_port': {prefix}shift_force drives the linkage "
                "and the ring stop makes the normal force")
        else:
            hint = "" if prefix else ", e.g. with config/conserving_port.yaml"
            inert[f"{prefix}shift_force"] = (
                f"{mode_name} is 'physical_signal' (set it to 'conserving_port'{hint})")
    return inert


def _fault_events_refusal(params: Mapping[str, object]) -> str:
    """Why fault events do nothing: '' when some clutch models a fault."""
    clutches = clutch_prefixes(params)
    if any(clutch_params["faults.enabled"] for _, clutch_params in clutches):
        return ""
    prefixes = [prefix for prefix, _ in clutches]
    if prefixes == [""]:
        return ("faults.enabled is false (set it to true, e.g. with "
                "config/faults_enabled.yaml)")
    return ("faults.enabled is false for every clutch ("
            + ", ".join(_clutch_parameter(prefix, "faults.enabled") for prefix in prefixes)
            + ")")


def _clutch_parameter(prefix: str, name: str) -> str:
    """A clutch's parameter as a file sets it: `name` for the single clutch, the
    `clutches.<clutch>.` one for a driveline's (it may also come from the top level)."""
    return f"clutches.{prefix[:-1]}.{name}" if prefix else name


def pop_due_events(pending: list[Event], time_s: float, period_s: float) -> list[Event]:
    """Take from the time-sorted `pending` the events due at the tick at `time_s`: those at
    or before it (within rounding of the tick times)."""
    due = []
    while pending and pending[0].time_s <= time_s + 1e-9 * period_s:
        due.append(pending.pop(0))
    return due


def _number(where: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def parse_scenario(document: object, source: str = "scenario",
                   directory: Path = Path()) -> Scenario:
    """Check a parsed scenario document and build a Scenario (raises ScenarioError);
    `directory`: where the file is, which its `params:` is relative to."""
    if not isinstance(document, dict):
        raise ScenarioError(f"{source}: expected a mapping with 'duration', 'inputs', 'events'")
    unknown = set(document) - {"duration", "initial", "inputs", "events", "params"}
    if unknown:
        raise ScenarioError(f"{source}: unknown key '{min(unknown)}'")
    if "duration" not in document:
        raise ScenarioError(f"{source}: 'duration' (simulated seconds) is required")
    duration_s = _number(f"{source}: duration", document["duration"])
    if duration_s <= 0.0:
        raise ScenarioError(f"{source}: duration must be greater than 0, got {duration_s:g}")
    return Scenario(duration_s, _parse_initial(document.get("initial") or {}, source),
                    _parse_inputs(document.get("inputs") or {}, source),
                    _parse_events(document.get("events") or [], source), document, source,
                    _parse_params_path(document.get("params"), source, directory))


def _parse_params_path(params: object, source: str, directory: Path) -> Path | None:
    if params is None:
        return None
    if not isinstance(params, str) or not params:
        raise ScenarioError(f"{source}: params: expected the path of a parameters file, "
                            f"got {params!r}")
    return directory / params


def _parse_initial(initial: object, source: str) -> dict[str, object]:
    if not isinstance(initial, dict):
        raise ScenarioError(f"{source}: initial must be a mapping")
    overrides = {}
    for key, value in initial.items():
        if key not in INITIAL_KEYS:
            raise ScenarioError(f"{source}: initial.{key} is not one of "
                                + ", ".join(INITIAL_KEYS))
        if key == "locked":
            if not isinstance(value, bool):
                raise ScenarioError(f"{source}: initial.locked must be true or false")
            overrides[INITIAL_KEYS[key]] = value
        else:
            overrides[INITIAL_KEYS[key]] = _number(f"{source}: initial.{key}", value)
    return overrides


def _parse_inputs(inputs: object, source: str) -> dict[str, Signal]:
    if not isinstance(inputs, dict):
        raise ScenarioError(f"{source}: inputs must be a mapping of input names")
    signals = {}
    for name, spec in inputs.items():
        if not isinstance(name, str) or not name:
            raise ScenarioError(f"{source}: inputs: an input name must be a non-empty string, "
                                f"got {name!r}")
        where = f"{source}: inputs.{name}"
        if isinstance(spec, dict):
            signals[name] = _parse_generator(spec, where)
        elif isinstance(spec, list) and spec:
            signals[name] = _parse_profile(spec, where)
        else:
            raise ScenarioError(f"{where}: expected a non-empty list of [time, value] points, "
                                "{sine: {...}} or {step: {...}}")
    return signals


def _parse_profile(points: list, where: str) -> Profile:
    parsed = []
    for index, point in enumerate(points):
        if not isinstance(point, list) or len(point) != 2:
            raise ScenarioError(f"{where}[{index}]: expected [time, value], got {point!r}")
        parsed.append((_number(f"{where}[{index}] time", point[0]),
                       _number(f"{where}[{index}] value", point[1])))
    for index in range(1, len(parsed)):
        if parsed[index][0] <= parsed[index - 1][0]:
            raise ScenarioError(f"{where}[{index}]: times must be strictly increasing")
    return Profile(parsed)


def _parse_generator(spec: dict, where: str) -> Sine | Step:
    if len(spec) != 1 or next(iter(spec)) not in ("sine", "step"):
        got = ", ".join(map(str, spec)) or "nothing"
        raise ScenarioError(f"{where}: expected exactly one of sine, step, got {got}")
    kind, settings = next(iter(spec.items()))
    where = f"{where}.{kind}"
    settings = {} if settings is None else settings  # a bare `step:` takes every default
    if not isinstance(settings, dict):
        raise ScenarioError(f"{where}: expected a mapping of settings, got {settings!r}")
    keys = SINE_KEYS if kind == "sine" else STEP_KEYS
    unknown = [key for key in settings if key not in keys]
    if unknown:
        raise ScenarioError(f"{where}: unknown key {unknown[0]!r} (expected "
                            + ", ".join(keys) + ")")
    values = {key: _number(f"{where}.{key}", settings[key]) if key in settings else default
              for key, default in keys.items()}
    if kind == "step":
        return Step(values["height"], values["offset"], values["start_time"])
    if values["frequency"] < 0.0:
        raise ScenarioError(f"{where}.frequency: must be at least 0, got {values['frequency']:g}")
    return Sine(values["amplitude"], values["frequency"], values["phase"], values["offset"],
                values["start_time"])


def _parse_events(events: object, source: str) -> list[Event]:
    if not isinstance(events, list):
        raise ScenarioError(f"{source}: events must be a list")
    parsed = []
    for index, event in enumerate(events):
        where = f"{source}: events[{index}]"
        if not isinstance(event, dict) or set(event) != {"time", "action"}:
            raise ScenarioError(f"{where}: expected {{time: ..., action: ...}}")
        time_s = _number(f"{where}.time", event["time"])
        if time_s < 0.0:
            raise ScenarioError(f"{where}.time: must be at least 0")
        if event["action"] not in EVENT_ACTIONS:
            raise ScenarioError(f"{where}.action: {event['action']!r} is not one of "
                                + ", ".join(EVENT_ACTIONS))
        parsed.append(Event(time_s, event["action"]))
    return sorted(parsed, key=lambda e: e.time_s)


def load_scenario(path: str | Path) -> Scenario:
    """The scenario file at `path`; the parameters file it names must exist."""
    scenario = parse_scenario(read_yaml(path, "scenario"), f"scenario '{path}'",
                              Path(path).parent)
    if scenario.params_path is not None and not scenario.params_path.is_file():
        raise ScenarioError(f"{scenario.source}: params: no file {scenario.params_path}")
    return scenario
