"""The latest command of each input, with rejection of bad values and timeouts."""

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from clutch_sim.config.actuator_commands import COMMAND_LIMITS, COMMAND_UNITS, actuator_command
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.model.driveline import command_names as driveline_command_names
from clutch_sim.model.plant import Inputs
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC

FORCE_COMMANDS = ("normal_force", "shift_force")
TORQUE_COMMANDS = ("drive_torque", "load_torque")
COMMAND_NAMES = FORCE_COMMANDS + TORQUE_COMMANDS  # in the order of Inputs' fields
ACTUATOR_COMMANDS = tuple(COMMAND_LIMITS)  # an actuator model's, after them
# By the kind of command (a driveline's `c1/normal_force` is of kind normal_force, its
# `engine/torque` of kind torque): the parameter that bounds its magnitude, and its unit.
LIMIT_PARAMETERS = {"normal_force": "limits.max_force", "shift_force": "limits.max_force",
                    "drive_torque": "limits.max_torque", "load_torque": "limits.max_torque",
                    "torque": "limits.max_torque", **COMMAND_LIMITS}
UNITS = {"normal_force": "N", "shift_force": "N", "drive_torque": "N m", "load_torque": "N m",
         "torque": "N m", **COMMAND_UNITS}


def command_kind(name: str) -> str:
    return name.rsplit("/", 1)[-1]


def is_command_name(name: str) -> bool:
    """Whether any plant can have this input: the single clutch's, or a driveline's
    `<clutch>/normal_force`, `<clutch>/shift_force`, `<shaft>/torque`."""
    if name in COMMAND_NAMES or name in ACTUATOR_COMMANDS:
        return True
    element, _, kind = name.rpartition("/")
    return bool(element) and "/" not in element and kind in ("normal_force", "shift_force",
                                                              "torque", *ACTUATOR_COMMANDS)


def command_defaults(params: Mapping[str, object]) -> dict[str, float]:
    """Every command of the plant, in input order, with the value it holds until one
    arrives: forces, pressures and travels zero, torques their parameter default."""
    driveline = getattr(params, "driveline", None)
    if driveline is None:
        actuator = actuator_command(params)
        return {"normal_force": 0.0, "shift_force": 0.0,
                "drive_torque": params["plant.drive_torque"],
                "load_torque": params["plant.load_torque"],
                **({actuator: 0.0} if actuator else {})}
    torques = {f"{shaft.name}/torque": shaft.torque_nm for shaft in driveline.shafts}
    return {name: torques.get(name, 0.0) for name in driveline_command_names(params)}


def state_impairment_items(params) -> tuple:
    """The impairments (config.impairments.Impairment) of a state topic the plant
    publishes, in `names` order: those not on one of its command topics."""
    topics = command_topics(params)
    return tuple(item for item in params.impairments.items if item.topic not in topics)


def command_impairment_items(params) -> tuple:
    """The impairments of a command topic the plant takes, in `names` order."""
    topics = command_topics(params)
    return tuple(item for item in params.impairments.items if item.topic in topics)


def command_topics(params) -> tuple[str, ...]:
    """The topics the plant takes commands on: each command's (Float64), then
    ros2_control's joint_commands (JointState)."""
    return (*command_defaults(params), JOINT_COMMANDS_TOPIC)


def command_refusals(params: Mapping[str, object]) -> dict[str, str]:
    """Commands the plant refuses whatever their value: the normal force of a clutch whose
    actuator model takes a pressure or a travel instead."""
    refusals = {}
    for prefix, clutch_params in clutch_prefixes(params):
        actuator = actuator_command(clutch_params)
        if actuator:
            refusals[f"{prefix}normal_force"] = (
                f"the clutch has a {clutch_params['actuator.model']} actuator: command "
                f"{prefix}{actuator} instead")
    return refusals


def accepted_commands(params: Mapping[str, object]) -> dict[str, float]:
    """The commands the plant takes, in input order, with their defaults: every one of
    command_defaults but those it refuses whatever their value (command_refusals)."""
    refused = command_refusals(params)
    return {name: value for name, value in command_defaults(params).items()
            if name not in refused}


def inputs_factory(params: Mapping[str, object]) -> Callable[[list[float]], tuple]:
    """How the plant takes its inputs: the single clutch's Inputs (the actuator command
    last, if any), a driveline's tuple."""
    if getattr(params, "driveline", None) is not None:
        return tuple
    return lambda values: Inputs(*values)


def command_limits(params: Mapping[str, object]) -> dict[str, float]:
    """The largest accepted magnitude of each command (an actuator model's from its
    clutch's own parameters)."""
    clutches = dict(clutch_prefixes(params))
    limits = {}
    for name in command_defaults(params):
        kind = command_kind(name)
        owner = clutches[name[:-len(kind)]] if kind in ACTUATOR_COMMANDS else params
        limits[name] = owner[LIMIT_PARAMETERS[kind]]
    return limits


def command_refusal(name: str, value: float, limits: Mapping[str, float],
                    refusals: Mapping[str, str] | None = None) -> str:
    """Why the command value is rejected: '' when it is accepted. `refusals`: the commands
    refused whatever their value (command_refusals)."""
    if refusals and name in refusals:
        return refusals[name]
    if not math.isfinite(value):
        return "not finite"
    if abs(value) > limits[name]:
        kind = command_kind(name)
        return f"beyond {LIMIT_PARAMETERS[kind]} ({limits[name]:g} {UNITS[kind]})"
    return ""


@dataclass
class CommandHealth:
    """For diagnostics: rejected values and timeouts per command, and the last rejection."""

    rejected: dict[str, int] = field(default_factory=dict)
    timeouts: dict[str, int] = field(default_factory=dict)
    timed_out_now: set[str] = field(default_factory=set)
    last_rejection: str = ""  # e.g. "load_torque = -1e+300 (beyond limits.max_torque ...)"


class CommandInputs:
    """Holds the last good value of each command and when it arrived (simulated time, s).

    A non-finite value, or one beyond its limit, is rejected and the last good value stays.
    With a timeout > 0, a force command older than the timeout falls back to zero (disengage)
    and a torque command to its parameter default; a fresh command ends the fallback.
    """

    def __init__(self, defaults: Mapping[str, float], timeout_s: float,
                 limits: Mapping[str, float], make_inputs: Callable[[list[float]], tuple],
                 refusals: Mapping[str, str] | None = None):
        """`defaults`: every command in input order with its fallback value; `refusals`:
        those refused whatever their value, with why (command_refusals)."""
        self.defaults = dict(defaults)
        self.names = tuple(defaults)
        self._make_inputs = make_inputs
        self.timeout_s = timeout_s
        self.limits = dict(limits)
        self.refusals = dict(refusals or {})
        self._values: dict[str, float] = {}
        self._received_s: dict[str, float] = {}
        self.health = CommandHealth()
        self._unchanged: Inputs | None = None  # the last result, while no command arrives

    def set_defaults(self, defaults: Mapping[str, float]) -> None:
        """New fallback values (a live parameter change)."""
        self.defaults.update(defaults)
        self._unchanged = None

    def receive(self, name: str, value: float, now_s: float) -> str:
        """Store a command; returns why it was rejected (and counts it), '' if accepted."""
        if name not in self.defaults:
            return "not an input of this plant"
        refusal = self.refusal(name, value)
        if refusal:
            self.health.rejected[name] = self.health.rejected.get(name, 0) + 1
            self.health.last_rejection = f"{name} = {value:g} ({refusal})"
            return refusal
        self._values[name] = value
        self._received_s[name] = now_s
        self.health.timed_out_now.discard(name)
        self._unchanged = None
        return ""

    def refusal(self, name: str, value: float) -> str:
        """Why `receive` would reject the value ('' if it would take it)."""
        return command_refusal(name, value, self.limits, self.refusals)

    def refuse(self, topic: str, reason: str) -> None:
        """Count a message refused whole (a joint_commands message of the wrong layout)."""
        self.health.rejected[topic] = self.health.rejected.get(topic, 0) + 1
        self.health.last_rejection = f"{topic} message ({reason})"

    def inputs(self, now_s: float) -> tuple:
        """The inputs to hold from `now_s` on (the same object while nothing changed)."""
        if self._unchanged is not None and self.timeout_s == 0.0:
            return self._unchanged
        self._unchanged = self._make_inputs([self._value(name, now_s) for name in self.names])
        return self._unchanged

    def _value(self, name: str, now_s: float) -> float:
        if name not in self._values:
            return self.defaults[name]
        if self.timeout_s > 0.0 and now_s - self._received_s[name] > self.timeout_s:
            if name not in self.health.timed_out_now:
                self.health.timed_out_now.add(name)
                self.health.timeouts[name] = self.health.timeouts.get(name, 0) + 1
            return self.defaults[name]
        return self._values[name]
