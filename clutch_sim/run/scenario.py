"""Scenario files: a duration, optional initial state, input profiles and events.

Input profiles are [time, value] points, linear in between and held before the first and
after the last point. Events fire at the first publish instant at or after their time.
"""

import bisect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from clutch_sim.config.params_file import read_yaml
from clutch_sim.model.plant import Inputs
from clutch_sim.run.commands import COMMAND_NAMES, command_limits, command_refusal

EVENT_ACTIONS = ("trigger_fault", "reset_fault", "reset")
INITIAL_KEYS = {"base_speed": "initial.base_speed", "follower_speed": "initial.follower_speed",
                "locked": "initial.locked"}


class ScenarioError(ValueError):
    """A malformed scenario; the message names the file and the offending key."""


class Profile:
    """Piecewise-linear signal through [time_s, value] points."""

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


@dataclass(frozen=True)
class Event:
    time_s: float
    action: str


@dataclass
class Scenario:
    duration_s: float
    initial_overrides: dict[str, object] = field(default_factory=dict)
    profiles: dict[str, Profile] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    document: dict = field(default_factory=dict)  # as read, for recording
    source: str = "scenario"  # how errors name it, e.g. "scenario 'engagement.yaml'"

    def inputs_at(self, time_s: float, default_drive_nm: float, default_load_nm: float) -> Inputs:
        """Commands at `time_s`; unprofiled torques take the given defaults, forces zero."""
        def value(name: str, default: float) -> float:
            profile = self.profiles.get(name)
            return default if profile is None else profile(time_s)

        return Inputs(value("normal_force", 0.0), value("shift_force", 0.0),
                      value("drive_torque", default_drive_nm),
                      value("load_torque", default_load_nm))


def check_limits(scenario: Scenario, params: Mapping[str, object]) -> None:
    """Refuse (ScenarioError) an input point the node would reject as a command. Checking
    the points is enough: a profile is linear between them."""
    limits = command_limits(params)
    for name, profile in scenario.profiles.items():
        for time_s, value in zip(profile.times_s, profile.values, strict=True):
            refusal = command_refusal(name, value, limits)
            if refusal:
                raise ScenarioError(f"{scenario.source}: inputs.{name} at t = {time_s:g} s: "
                                    f"{value:g} is {refusal}")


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


def parse_scenario(document: object, source: str = "scenario") -> Scenario:
    """Check a parsed scenario document and build a Scenario (raises ScenarioError)."""
    if not isinstance(document, dict):
        raise ScenarioError(f"{source}: expected a mapping with 'duration', 'inputs', 'events'")
    unknown = set(document) - {"duration", "initial", "inputs", "events"}
    if unknown:
        raise ScenarioError(f"{source}: unknown key '{min(unknown)}'")
    if "duration" not in document:
        raise ScenarioError(f"{source}: 'duration' (simulated seconds) is required")
    duration_s = _number(f"{source}: duration", document["duration"])
    if duration_s <= 0.0:
        raise ScenarioError(f"{source}: duration must be greater than 0, got {duration_s:g}")
    return Scenario(duration_s, _parse_initial(document.get("initial") or {}, source),
                    _parse_inputs(document.get("inputs") or {}, source),
                    _parse_events(document.get("events") or [], source), document, source)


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


def _parse_inputs(inputs: object, source: str) -> dict[str, Profile]:
    if not isinstance(inputs, dict):
        raise ScenarioError(f"{source}: inputs must be a mapping of input names")
    profiles = {}
    for name, points in inputs.items():
        where = f"{source}: inputs.{name}"
        if name not in COMMAND_NAMES:
            raise ScenarioError(f"{where}: not one of " + ", ".join(COMMAND_NAMES))
        if not isinstance(points, list) or not points:
            raise ScenarioError(f"{where}: expected a non-empty list of [time, value] points")
        parsed = []
        for index, point in enumerate(points):
            if not isinstance(point, list) or len(point) != 2:
                raise ScenarioError(f"{where}[{index}]: expected [time, value], got {point!r}")
            parsed.append((_number(f"{where}[{index}] time", point[0]),
                           _number(f"{where}[{index}] value", point[1])))
        for index in range(1, len(parsed)):
            if parsed[index][0] <= parsed[index - 1][0]:
                raise ScenarioError(f"{where}[{index}]: times must be strictly increasing")
        profiles[name] = Profile(parsed)
    return profiles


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
    return parse_scenario(read_yaml(path, "scenario"), f"scenario '{path}'")
