"""Validation of a parameter set against the contract in `parameter_schema`.

`validate()` either returns a complete, typed, read-only `Params` or raises one
`ParameterError` that names the parameter, its value and the rule it breaks.
"""

import difflib
import itertools
from collections.abc import Mapping

from clutch_sim.config.actuator_commands import COMMANDS
from clutch_sim.config.driveline import (
    Driveline,
    graph_value,
    is_driveline_name,
    is_graph_name,
    is_replaced_name,
    resolve_driveline,
)
from clutch_sim.config.impairments import (
    NO_IMPAIRMENTS,
    Impairments,
    check_fixed_at_start,
    is_impairment_name,
    parse_impairments,
)
from clutch_sim.config.joints import (
    EFFORT_COMMAND_JOINTS,
    POSITION_COMMAND_JOINTS,
    check_joints,
    resolved_effort_command_joints,
    resolved_position_command_joints,
)
from clutch_sim.config.schema import PARAMETERS, PARAMETERS_BY_NAME, defaults
from clutch_sim.config.values import ParameterError, check_range, coerce

ACTUATOR_MODEL = "actuator.model"
TRIGGER_TOPIC = "sim.trigger_topic"

__all__ = ["ParameterError", "Params", "unknown_parameter", "validate"]


class Params(Mapping):
    """A validated, complete parameter set, read by dotted name: `params["plant.base_inertia"]`.
    `driveline` is None for the single-clutch plant, else the driveline the sections
    describe (their values are in the set too, under their dotted names). `impairments`:
    the `impairments.*` section (empty without one; its values are in the set too)."""

    def __init__(self, values: dict[str, object], given: dict[str, object],
                 driveline: Driveline | None = None, impairments: Impairments = NO_IMPAIRMENTS):
        self._values = dict(values)
        self._given = dict(given)
        self.driveline = driveline
        self.impairments = impairments

    def __getitem__(self, name: str) -> object:
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    @property
    def given(self) -> Mapping[str, object]:
        """The values the parameter set was given (the rest are defaults)."""
        return self._given

    def replace(self, changes: Mapping[str, object]) -> "Params":
        """A validated copy with `changes` applied on top of the values given so far
        (raises ParameterError). A driveline's graph is fixed: changing it is refused."""
        if self.driveline is not None:
            for name, value in changes.items():
                if is_graph_name(name) and graph_value(self._values, name) != value:
                    raise ParameterError(name, value, "the driveline's graph (driveline.*, "
                                                      "what an element joins, ratios, one_way, "
                                                      "initial_twist) is fixed at start")
        changed = validate({**self._given, **changes})
        if (self.driveline is not None and not self.driveline.needs_general_solver
                and changed.driveline.needs_general_solver):
            name = next(n for n in changes if n.endswith(".quadratic_drag"))
            raise ParameterError(name, changes[name], "cannot turn on live: this driveline "
                                 "started without any quadratic drag, on the solver of rigid "
                                 "groups; give the shaft a quadratic_drag > 0 in the file")
        check_fixed_at_start(self.impairments, changed.impairments, changed.given)
        for name, before, after in _actuator_models(self, changed):
            if before != after:
                raise ParameterError(name, after, f"is fixed at start (it is {before}): "
                                                  "restart with the new actuator model")
        return changed

    def to_dict(self) -> dict[str, object]:
        """Plain values (lists for vectors), e.g. for YAML or JSON; a driveline's without the
        single-clutch parameters its sections replace (so they validate again)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in self._values.items()
                if self.driveline is None or not is_replaced_name(k)}


def _actuator_models(before: Params, after: Params):
    """(name, model before, model after) of every clutch's actuator.model."""
    yield ACTUATOR_MODEL, before[ACTUATOR_MODEL], after[ACTUATOR_MODEL]
    if before.driveline is not None:
        for old, new in zip(before.driveline.clutches, after.driveline.clutches, strict=True):
            yield (f"clutches.{old.name}.{ACTUATOR_MODEL}", old.params[ACTUATOR_MODEL],
                   new.params[ACTUATOR_MODEL])


def unknown_parameter(name: str, value: object) -> ParameterError:
    """The refusal of a name that is no parameter, with the closest one as a hint."""
    close = difflib.get_close_matches(name, PARAMETERS_BY_NAME, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return ParameterError(name, value, f"unknown parameter{hint}")


def validate(values: Mapping[str, object]) -> Params:
    """Check `values` (dotted names; missing ones take their defaults) and return Params.
    Any name of a driveline section (`driveline.*`, `shafts.*`, `clutches.*`, `gears.*`,
    `planetaries.*`, `springs.*`) makes it a driveline; `impairments.*` names give
    Params.impairments (their topics are checked against the plant in the run layer)."""
    section = {name: value for name, value in values.items() if is_impairment_name(name)}
    plant = _validate_plant({name: value for name, value in values.items()
                             if name not in section})
    if not section:
        return plant
    return Params({**plant, **section}, values, plant.driveline,
                  parse_impairments(section, plant["sim.publish_rate"]))


def _validate_plant(values: Mapping[str, object]) -> Params:
    """The Params of everything but the impairments."""
    top = {name: value for name, value in values.items() if not is_driveline_name(name)}
    driveline_values = {name: value for name, value in values.items()
                        if is_driveline_name(name)}
    if not driveline_values:
        return _with_joints(Params(_validate_single(top), values))
    for name, value in top.items():
        if is_replaced_name(name):
            raise ParameterError(name, value, "not used with a driveline: the driveline.*, "
                                              "shafts.*, clutches.* and gears.* sections "
                                              "replace it")
    merged = _validate_single(top)
    driveline = resolve_driveline(driveline_values, merged, top,
                                  lambda clutch: Params(_validate_single(clutch), clutch))
    return _with_joints(Params({**merged, **driveline_values}, values, driveline))


def implied_trigger_topic(values: Mapping[str, object]) -> str:
    """What `sim.trigger_topic` means when not given, from dotted values: a single clutch's
    actuator model command, else normal_force (a driveline names its own)."""
    if any(is_driveline_name(name) for name in values):
        return PARAMETERS_BY_NAME[TRIGGER_TOPIC].default
    return COMMANDS.get(values.get(ACTUATOR_MODEL), PARAMETERS_BY_NAME[TRIGGER_TOPIC].default)


def _with_joints(params: Params) -> Params:
    """`params` holding the effort command joints and the trigger topic that apply, the
    joints checked."""
    trigger_topic = (params.given[TRIGGER_TOPIC] if TRIGGER_TOPIC in params.given
                     else implied_trigger_topic(params.given))
    resolved = Params({**params, TRIGGER_TOPIC: trigger_topic,
                       EFFORT_COMMAND_JOINTS: resolved_effort_command_joints(
                           params, params.given),
                       POSITION_COMMAND_JOINTS: resolved_position_command_joints(
                           params, params.given)}, params.given, params.driveline)
    check_joints(resolved)
    return resolved


def _validate_single(values: Mapping[str, object]) -> dict[str, object]:
    """The single-clutch parameters: every one checked, defaults filled in."""
    for name in values:
        if name not in PARAMETERS_BY_NAME:
            raise unknown_parameter(name, values[name])
    merged = defaults()
    for spec in PARAMETERS:
        if spec.name in values:
            merged[spec.name] = coerce(spec, values[spec.name])
    for spec in PARAMETERS:
        check_range(spec, merged[spec.name])
    _check_cross_rules(merged)
    return merged


def _check_cross_rules(p: dict[str, object]) -> None:
    """Rules that involve more than one parameter."""
    if p["geometry.inner_diameter"] >= p["geometry.outer_diameter"]:
        raise ParameterError(
            "geometry.inner_diameter", p["geometry.inner_diameter"],
            f"must be less than geometry.outer_diameter ({p['geometry.outer_diameter']:g})")
    _check_friction_tables(p)
    _check_actuator(p)
    ratio = p["sim.step_rate"] / p["sim.publish_rate"]
    if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ParameterError(
            "sim.step_rate", p["sim.step_rate"],
            f"must be a whole multiple of sim.publish_rate ({p['sim.publish_rate']:g})")
    if p["initial.locked"] and p["initial.base_speed"] != p["initial.follower_speed"]:
        raise ParameterError(
            "initial.follower_speed", p["initial.follower_speed"],
            f"must equal initial.base_speed ({p['initial.base_speed']:g}) when initial.locked "
            "is true")
    _check_within_limits(p)
    if p["joints.base_name"] == p["joints.follower_name"]:
        raise ParameterError("joints.follower_name", p["joints.follower_name"],
                             "must differ from joints.base_name")


def _check_friction_tables(p: dict[str, object]) -> None:
    """The rules of the block reference for the tables the chosen friction model uses."""
    model = p["friction.model"]
    minimum_points = 3 if p["friction.interpolation"] == "smooth" else 2
    kinetic_vector = p["friction.kinetic_coefficient_vector"]
    static_vector = p["friction.static_coefficient_vector"]
    if model in ("fixed", "velocity"):
        kinetic_values = (
            (p["friction.kinetic_coefficient"],) if model == "fixed" else kinetic_vector)
        highest_kinetic = max(kinetic_values)
        if p["friction.static_coefficient"] <= highest_kinetic:
            raise ParameterError(
                "friction.static_coefficient", p["friction.static_coefficient"],
                f"must be greater than the kinetic coefficient ({highest_kinetic:g})")
    if model in ("velocity", "temperature_velocity"):
        _check_breakpoints(p, "friction.relative_velocity_vector", minimum_points)
    if model in ("temperature", "temperature_velocity"):
        _check_breakpoints(p, "friction.temperature_vector", minimum_points)
    if model == "velocity":
        _check_length(p, "friction.kinetic_coefficient_vector",
                      "friction.relative_velocity_vector")
    if model == "temperature":
        _check_length(p, "friction.kinetic_coefficient_vector", "friction.temperature_vector")
    if model in ("temperature", "temperature_velocity"):
        _check_length(p, "friction.static_coefficient_vector", "friction.temperature_vector")
    if model == "temperature_velocity":
        rows = len(p["friction.temperature_vector"])
        columns = len(p["friction.relative_velocity_vector"])
        matrix = p["friction.kinetic_coefficient_matrix"]
        if len(matrix) != rows * columns:
            raise ParameterError(
                "friction.kinetic_coefficient_matrix", matrix,
                f"must have {rows} x {columns} = {rows * columns} values (rows = "
                "temperature_vector, columns = relative_velocity_vector), has "
                f"{len(matrix)}")
    if model in ("temperature", "temperature_velocity"):
        temperatures = p["friction.temperature_vector"]
        for row, static in enumerate(static_vector):
            if model == "temperature":
                kinetic_row = (kinetic_vector[row],)
            else:
                columns = len(p["friction.relative_velocity_vector"])
                kinetic_row = p["friction.kinetic_coefficient_matrix"][
                    row * columns:(row + 1) * columns]
            if static <= max(kinetic_row):
                raise ParameterError(
                    "friction.static_coefficient_vector", static_vector,
                    f"must be greater than the kinetic coefficient ({max(kinetic_row):g}) at "
                    f"temperature {temperatures[row]:g} K")


def _check_actuator(p: dict[str, object]) -> None:
    """An actuator model drives the normal force (physical-signal mode), through tables
    that make sense."""
    model = p["actuator.model"]
    if model != "ideal" and p["geometry.shift_linkage_control"] == "conserving_port":
        raise ParameterError("geometry.shift_linkage_control", "conserving_port",
                             f"cannot be used with actuator.model {model}: an actuator model "
                             "drives the normal force (physical_signal)")
    if model == "hydraulic":
        _check_breakpoints(p, "actuator.hydraulic.oil_temperature_vector", 2)
        _check_length(p, "actuator.hydraulic.conductance_vector",
                      "actuator.hydraulic.oil_temperature_vector")
    if model == "electromechanical":
        _check_breakpoints(p, "actuator.electromechanical.travel_vector", 2)
        _check_length(p, "actuator.electromechanical.force_vector",
                      "actuator.electromechanical.travel_vector")
        forces = p["actuator.electromechanical.force_vector"]
        if forces[0] != 0.0 or any(b < a for a, b in itertools.pairwise(forces)):
            raise ParameterError("actuator.electromechanical.force_vector", forces,
                                 "must start at 0 (the kiss point) and never decrease")
        last_travel = p["actuator.electromechanical.travel_vector"][-1]
        if p["actuator.electromechanical.max_travel"] > last_travel:
            raise ParameterError("actuator.electromechanical.max_travel",
                                 p["actuator.electromechanical.max_travel"],
                                 f"must not exceed the last travel of travel_vector "
                                 f"({last_travel:g})")


def _check_breakpoints(p: dict[str, object], name: str, minimum_points: int) -> None:
    points = p[name]
    if len(points) < minimum_points:
        interpolation = (p["friction.interpolation"] if name.startswith("friction.")
                         else "linear")
        raise ParameterError(
            name, points,
            f"needs at least {minimum_points} breakpoints for {interpolation} interpolation")
    if any(b <= a for a, b in itertools.pairwise(points)):
        raise ParameterError(name, points, "breakpoints must be strictly increasing")


def _check_length(p: dict[str, object], name: str, breakpoints_name: str) -> None:
    if len(p[name]) != len(p[breakpoints_name]):
        raise ParameterError(
            name, p[name],
            f"must have as many values as {breakpoints_name} ({len(p[breakpoints_name])})")


# Parameters whose magnitude the limits bound: name -> the limit parameter.
_LIMITED_BY = {"plant.drive_torque": "limits.max_torque",
               "plant.load_torque": "limits.max_torque",
               "initial.base_speed": "limits.max_speed",
               "initial.follower_speed": "limits.max_speed",
               "thermal.initial_temperature": "limits.max_temperature",
               "thermal.ambient_temperature": "limits.max_temperature"}


def _check_within_limits(p: dict[str, object]) -> None:
    for name, limit_name in _LIMITED_BY.items():
        if abs(p[name]) > p[limit_name]:
            raise ParameterError(name, p[name],
                                 f"must be within {limit_name} ({p[limit_name]:g})")
