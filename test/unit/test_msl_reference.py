"""The driveline against the Modelica Standard Library's published reference results.

Each case is one of MSL's rotational examples (Modelica.Mechanics.Rotational.Examples) built
only from elements we have, with the reference results of MAP-LIB_ReferenceResults v4.1.0
(Dymola, DASSL, tolerance 1e-6; the columns used, in test/data/msl/, README there). The
model is read from MSL's source, never copied: inputs are written here as the functions of
time MSL's blocks define, and every MSL friction element becomes our default cone clutch:

- kinetic coefficient s mu, static s peak mu (MSL's peak 1 as 1.0001: ours must exceed the
  kinetic one), normal force cgeo fn_max f_normalized / (s r_eff), so that the sliding torque
  is MSL's cgeo mu fn and the breakaway torque its peak cgeo mu fn; the scale s <= 1 keeps
  the static coefficient at most half the schema's bound. MSL's element is free exactly when
  fn <= 0, so our threshold force is 0.
- MSL's Clutch and OneWayClutch: base flange_a, follower flange_b (w_rel = w_b - w_a is our
  slip). A Brake's two flanges are one shaft braked against the housing: base `ground`,
  follower that shaft. MSL's friction torque tau acts as -tau on the shaft, ours tau_c acts
  on the follower and opposes the slip the same way, so tau_c = -tau and the speeds agree.
- IdealPlanetary: w_sun + ratio w_ring = (1 + ratio) w_carrier, as ours. An IdealGear with a
  moving support (ElasticBearing) is the planetary with sun = flange_a, ring = support,
  carrier = flange_b and ratio = gear ratio - 1.
- A Damper to the housing is shaft damping; SpringDamper and Spring are our springs (base
  flange_a, follower flange_b: twist phi_b - phi_a).
- QuadraticSpeedDependentTorque tau_nominal (w / w_nominal)^2 (TorqueDirection true) is
  `quadratic_drag` q = -tau_nominal / w_nominal^2 where the shaft turns forward, which the
  reference's load does throughout (checked).
- A member MSL leaves massless gets a small stand-in inertia (1e-4 of its lightest
  neighbour's where the spring network's frequency limit allows); a second run with ten times
  it shows the result does not depend on it.

Inputs are held over each plant step at their value at the step's midpoint. The step rate
(10 kHz) and the velocity tolerance (1e-3 rad/s) are the defaults. Acceptance (issue 23):
every shaft speed, slip and spring twist within 1 % of its reference range over the run, and
every lock and release within 2 ms or one reference output interval, whichever is larger.
"""

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.config.schema import MAX_COEFFICIENT, defaults
from clutch_sim.model.driveline import command_names, make_plant
from clutch_sim.model.geometry import effective_radius_m

DATA = Path(__file__).resolve().parents[1] / "data" / "msl"
_CONE = defaults()
R_EFF_M = effective_radius_m(_CONE["geometry.outer_diameter"],
                             _CONE["geometry.inner_diameter"], _CONE["geometry.half_angle"])
SPEED_TOLERANCE = 0.01  # of the reference signal's range over the run
TIMING_TOLERANCE_S = 2e-3  # or one reference output interval, whichever is larger
STAND_IN = 1e-4  # a massless member's inertia, relative to its lightest neighbour's
MSL_MIN_PEAK = 1.0001  # MSL's peak 1: our static coefficient must exceed the kinetic one


@dataclass(frozen=True)
class MslFriction:
    """An MSL Clutch, Brake or OneWayClutch with a constant mu_pos (every example here)."""

    fn_max_n: float
    cgeo: float = 1.0
    mu: float = 0.5  # MSL's default mu_pos = [0, 0.5]
    peak: float = 1.0

    @property
    def scale(self) -> float:
        return min(1.0, 0.5 * MAX_COEFFICIENT / (max(self.peak, MSL_MIN_PEAK) * self.mu))

    def fields(self, name: str) -> dict[str, float]:
        """Our clutch `name`'s friction parameters."""
        return {f"clutches.{name}.friction.kinetic_coefficient": self.scale * self.mu,
                f"clutches.{name}.friction.static_coefficient":
                    self.scale * max(self.peak, MSL_MIN_PEAK) * self.mu,
                f"clutches.{name}.friction.threshold_force": 0.0}

    def normal_force_n(self, f_normalized: float) -> float:
        return self.cgeo * self.fn_max_n * f_normalized / (self.scale * R_EFF_M)


# MSL's signal sources (Modelica.Blocks.Sources), as functions of time.
def step(t_s: float, start_s: float, height: float = 1.0, offset: float = 0.0) -> float:
    return offset + (0.0 if t_s < start_s else height)


def ramp(t_s: float, start_s: float, duration_s: float, height: float = 1.0) -> float:
    return height * min(max((t_s - start_s) / duration_s, 0.0), 1.0)


def sine(t_s: float, amplitude: float, frequency_hz: float, phase_rad: float = 0.0,
         offset: float = 0.0) -> float:
    return offset + amplitude * math.sin(2.0 * math.pi * frequency_hz * t_s + phase_rad)


def pulse(t_s: float, start_s: float, period_s: float, width_percent: float) -> float:
    if t_s < start_s:
        return 0.0
    return 1.0 if (t_s - start_s) % period_s < period_s * width_percent / 100.0 else 0.0


Columns = dict[str, np.ndarray]


@dataclass(frozen=True)
class Case:
    """One MSL example: our parameters, its inputs, and what to compare.

    `signals`: our signal ('<shaft>.speed', '<clutch>.slip', '<spring>.twist') -> its
    reference from the stored columns; `stuck`: our clutch -> whether the reference element
    holds, per row; `stand_ins`: shafts MSL leaves massless (a small inertia stands in)."""

    name: str
    values: dict
    inputs: Callable[[float], dict[str, float]]  # command name -> value at a time
    signals: dict[str, Callable[[Columns], np.ndarray]]
    stuck: dict[str, Callable[[Columns], np.ndarray]] = field(default_factory=dict)
    stand_ins: tuple[str, ...] = ()


def mode_stuck(column: str) -> Callable[[Columns], np.ndarray]:
    """MSL's friction mode 0 (Stuck) of the element whose mode is `column`."""
    return lambda ref: ref[column] == 0


def driveline(shafts: dict[str, float], clutches: dict[str, tuple[str, str]] | None = None,
              **sections) -> dict:
    """Shafts by inertia, clutches by (base, follower), the rest as dotted names."""
    clutches = clutches or {}
    values = {"driveline.shafts": list(shafts), "driveline.clutches": list(clutches)}
    for name, inertia in shafts.items():
        values[f"shafts.{name}.inertia"] = inertia
    for name, (base, follower) in clutches.items():
        values[f"clutches.{name}.base"] = base
        values[f"clutches.{name}.follower"] = follower
    return {**values, **sections}


# CoupledClutches: J1 -clutch1-> J2 -clutch2-> J3 -clutch3-> J4, a sine torque on J1; clutch1
# closed along a cosine, clutch2 and clutch3 stepped on. Our own check of it is the control
# case: it needs only the elements we had before issue 23.
COUPLED = MslFriction(fn_max_n=20.0, peak=1.1)
COUPLED_CLUTCHES = Case(
    name="CoupledClutches",
    values=driveline(
        {"J1": 1.0, "J2": 1.0, "J3": 1.0, "J4": 1.0},
        {"clutch1": ("J1", "J2"), "clutch2": ("J2", "J3"), "clutch3": ("J3", "J4")},
        **{"shafts.J1.initial_speed": 10.0},
        **COUPLED.fields("clutch1"), **COUPLED.fields("clutch2"), **COUPLED.fields("clutch3")),
    inputs=lambda t: {
        "J1/torque": sine(t, 10.0, 5.0),
        "clutch1/normal_force": COUPLED.normal_force_n(sine(t, 1.0, 0.2, 1.570796326794897)),
        "clutch2/normal_force": COUPLED.normal_force_n(step(t, 0.4)),
        "clutch3/normal_force": COUPLED.normal_force_n(step(t, 0.9))},
    signals={
        "J1.speed": lambda ref: ref["J1.w"],
        "J2.speed": lambda ref: ref["J1.w"] + ref["clutch1.w_rel"],
        "J3.speed": lambda ref: ref["J1.w"] + ref["clutch1.w_rel"] + ref["clutch2.w_rel"],
        "J4.speed": lambda ref: (ref["J1.w"] + ref["clutch1.w_rel"] + ref["clutch2.w_rel"]
                                 + ref["clutch3.w_rel"]),
        "clutch1.slip": lambda ref: ref["clutch1.w_rel"],
        "clutch2.slip": lambda ref: ref["clutch2.w_rel"],
        "clutch3.slip": lambda ref: ref["clutch3.w_rel"]},
    stuck={name: mode_stuck(f"{name}.mode") for name in ("clutch1", "clutch2", "clutch3")})

# SimpleGearShift: the engine on the sun of a planetary (ratio 75/50), the load on its carrier
# against a quadratic speed-dependent torque; first gear with the brake holding the massless
# ring, then at 2 s a 0.1 s ramp hands over to the clutch locking ring and sun (direct drive).
GEAR_SHIFT = MslFriction(fn_max_n=100.0, cgeo=2.0)
W_NOMINAL_RAD_S = 10.471975511966  # 100 rpm
SIMPLE_GEAR_SHIFT = Case(
    name="SimpleGearShift",
    values=driveline(
        {"engine": 1.0, "ring": STAND_IN * 1.0, "load": 10.0},
        {"clutch": ("engine", "ring"), "brake": ("ground", "ring")},
        **{"driveline.planetaries": ["planetary"],
           "planetaries.planetary.sun": "engine", "planetaries.planetary.ring": "ring",
           "planetaries.planetary.carrier": "load", "planetaries.planetary.ratio": 75 / 50,
           "shafts.load.quadratic_drag": 20.0 / W_NOMINAL_RAD_S ** 2,
           "clutches.brake.initial.locked": True},  # MSL: the brake's mode is Stuck at 0
        **GEAR_SHIFT.fields("clutch"), **GEAR_SHIFT.fields("brake")),
    inputs=lambda t: {
        "engine/torque": step(t, 0.5, 20.0),
        "clutch/normal_force": GEAR_SHIFT.normal_force_n(ramp(t, 2.0, 0.1)),
        "brake/normal_force": GEAR_SHIFT.normal_force_n(1.0 - ramp(t, 2.0, 0.1))},
    signals={
        "engine.speed": lambda ref: ref["engine.w"],
        "load.speed": lambda ref: ref["load.w"],
        "ring.speed": lambda ref: ref["engine.w"] + ref["clutch.w_rel"],
        "clutch.slip": lambda ref: ref["clutch.w_rel"]},
    stuck={"clutch": mode_stuck("clutch.mode"), "brake": mode_stuck("brake.mode")},
    stand_ins=("ring",))


def one_way_case(name: str, inputs: Callable[[float], dict[str, float]]) -> Case:
    """OneWayClutch and OneWayClutchDisengaged: inertiaIn -oneWayClutch-> inertiaOut."""
    return Case(
        name=name,
        values=driveline(
            {"inertiaIn": 1.0, "inertiaOut": 1.0}, {"oneWayClutch": ("inertiaIn", "inertiaOut")},
            **{"shafts.inertiaIn.initial_speed": -0.5, "clutches.oneWayClutch.one_way": True},
            **ONE_WAY.fields("oneWayClutch")),
        inputs=inputs,
        signals={
            "inertiaIn.speed": lambda ref: ref["inertiaIn.w"],
            "inertiaOut.speed": lambda ref: ref["inertiaIn.w"] + ref["oneWayClutch.w_rel"],
            "oneWayClutch.slip": lambda ref: ref["oneWayClutch.w_rel"]},
        # Holding, Dymola keeps the slip at zero or a hair below (down to -1e-10); it slides
        # off from +1e-10 (its event hysteresis) and stays positive while sliding.
        stuck={"oneWayClutch": lambda ref: ref["oneWayClutch.w_rel"] <= 0.0})


ONE_WAY = MslFriction(fn_max_n=3.0, peak=25.0)
# A sine torque drives inertiaIn; the clutch is engaged by a pulse (0.3-0.95 s, 1.6 s on).
ONE_WAY_CLUTCH = one_way_case("OneWayClutch", lambda t: {
    "inertiaIn/torque": sine(t, 10.0, 3.0),
    "oneWayClutch/normal_force": ONE_WAY.normal_force_n(pulse(t, 0.3, 1.3, 50.0))})
# Never engaged (a plain freewheel): a sine torque about 0.3 N m drives inertiaIn against a
# constant 0.3 N m load on inertiaOut.
ONE_WAY_CLUTCH_DISENGAGED = one_way_case("OneWayClutchDisengaged", lambda t: {
    "inertiaIn/torque": sine(t, 10.0, 2.0, offset=0.3), "inertiaOut/torque": -0.3})

# Friction: inertia3 -clutch-> inertia2 -spring-> inertia1, braked at 0.5 s; a sine torque
# on inertia3 until 0.5 s.
FRICTION_CLUTCH = MslFriction(fn_max_n=160.0)
FRICTION_BRAKE = MslFriction(fn_max_n=1600.0)
FRICTION = Case(
    name="Friction",
    values=driveline(
        {"inertia3": 1.0, "inertia2": 0.05, "inertia1": 1.0},
        {"clutch": ("inertia3", "inertia2"), "brake": ("ground", "inertia1")},
        **{"shafts.inertia3.initial_speed": 100.0, "shafts.inertia2.initial_speed": 90.0,
           "shafts.inertia1.initial_speed": 90.0,
           "driveline.springs": ["spring"], "springs.spring.base": "inertia2",
           "springs.spring.follower": "inertia1", "springs.spring.stiffness": 160.0,
           "springs.spring.damping": 1.0},
        **FRICTION_CLUTCH.fields("clutch"), **FRICTION_BRAKE.fields("brake")),
    inputs=lambda t: {
        "inertia3/torque": sine(t, 200.0, 50.0 / math.pi) * step(t, 0.5, -1.0, 1.0),
        "clutch/normal_force": FRICTION_CLUTCH.normal_force_n(1.0),
        "brake/normal_force": FRICTION_BRAKE.normal_force_n(step(t, 0.5))},
    signals={
        "inertia3.speed": lambda ref: ref["inertia3.w"],
        "inertia2.speed": lambda ref: ref["inertia3.w"] + ref["clutch.w_rel"],
        "inertia1.speed": lambda ref: ref["inertia3.w"] + ref["clutch.w_rel"]
        + ref["spring.w_rel"],
        "clutch.slip": lambda ref: ref["clutch.w_rel"],
        "spring.twist": lambda ref: ref["spring.phi_rel"]},
    stuck={"clutch": mode_stuck("clutch.mode"), "brake": mode_stuck("brake.mode")})

# First: a sine torque on inertia1, an ideal gear (10) to inertia2, damped to the housing,
# and a spring to inertia3. No friction element. (FirstGrounded is the same model with the
# supports grounded; its reference results are identical, byte for byte.)
FIRST = Case(
    name="First",
    values=driveline(
        {"inertia1": 0.1, "inertia2": 2.0, "inertia3": 2.0},
        **{"driveline.gears": ["idealGear"], "gears.idealGear.base": "inertia1",
           "gears.idealGear.follower": "inertia2", "gears.idealGear.ratio": 10.0,
           "shafts.inertia2.damping": 10.0,
           "driveline.springs": ["spring"], "springs.spring.base": "inertia2",
           "springs.spring.follower": "inertia3", "springs.spring.stiffness": 1e4}),
    inputs=lambda t: {"inertia1/torque": sine(t, 10.0, 5.0)},
    # The damper joins inertia2 (flange_a) to the housing: w_rel = -w2.
    signals={
        "inertia1.speed": lambda ref: -10.0 * ref["damper.w_rel"],
        "inertia2.speed": lambda ref: -ref["damper.w_rel"],
        "inertia3.speed": lambda ref: ref["inertia3.w"],
        "spring.twist": lambda ref: ref["inertia3.phi"] + ref["damper.phi_rel"]})

# ElasticBearing: a ramped torque on shaft, an ideal gear (3) whose housing (5 kg m^2) sits
# on a stiff spring-damper to ground, and a spring from the massless gear output to the load.
# The output's stand-in is ten times STAND_IN: the network's frequency limit counts it on its
# own against the spring (1e-4 kg m^2 would make 503 Hz, above sim.step_rate / 20).
GEAR_RATIO = 3.0
ELASTIC_BEARING = Case(
    name="ElasticBearing",
    values=driveline(
        {"shaft": 1.0, "housing": 5.0, "output": 10.0 * STAND_IN * 1.0, "load": 50.0},
        **{"driveline.planetaries": ["idealGear"], "planetaries.idealGear.sun": "shaft",
           "planetaries.idealGear.ring": "housing", "planetaries.idealGear.carrier": "output",
           "planetaries.idealGear.ratio": GEAR_RATIO - 1.0,
           "driveline.springs": ["springDamper", "spring"],
           "springs.springDamper.base": "ground", "springs.springDamper.follower": "housing",
           "springs.springDamper.stiffness": 1e5, "springs.springDamper.damping": 5.0,
           "springs.spring.base": "output", "springs.spring.follower": "load",
           "springs.spring.stiffness": 1e3}),
    inputs=lambda t: {"shaft/torque": ramp(t, 0.0, 5.0, 100.0)},
    # The housing turns at springDamper.w_rel; the output at (w_shaft + 2 w_housing) / 3.
    signals={
        "shaft.speed": lambda ref: ref["shaft.w"],
        "housing.speed": lambda ref: ref["springDamper.w_rel"],
        "output.speed": lambda ref: (ref["shaft.w"]
                                     + (GEAR_RATIO - 1.0) * ref["springDamper.w_rel"])
        / GEAR_RATIO,
        "load.speed": lambda ref: ref["load.w"],
        "springDamper.twist": lambda ref: ref["springDamper.phi_rel"],
        "spring.twist": lambda ref: ref["load.phi"] - (
            ref["shaft.phi"] + (GEAR_RATIO - 1.0) * ref["springDamper.phi_rel"]) / GEAR_RATIO},
    stand_ins=("output",))

CASES = (COUPLED_CLUTCHES, SIMPLE_GEAR_SHIFT, ONE_WAY_CLUTCH, ONE_WAY_CLUTCH_DISENGAGED,
         FRICTION, FIRST, ELASTIC_BEARING)


# -- the reference -------------------------------------------------------------------------

@dataclass(frozen=True)
class Reference:
    columns: Columns
    stop_time_s: float
    interval_s: float  # the reference's output interval


def load_reference(name: str) -> Reference:
    """A stored reference file: its columns, and the run's stop time and output interval
    (the published rows' regular spacing, written in the file's first comment line)."""
    path = DATA / f"{name}.csv"
    with path.open() as stream:
        settings = dict(item.split("=") for item in stream.readline().lstrip("# ").split())
        rows = list(csv.reader(stream))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    columns = {label: body[:, i] for i, label in enumerate(header)}
    return Reference(columns, float(settings["StopTime"]), float(settings["Interval"]))


# -- our run -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Run:
    time_s: np.ndarray
    signals: dict[str, np.ndarray]  # '<shaft>.speed', '<clutch>.slip', '<spring>.twist'
    locked: dict[str, np.ndarray]


def simulate(case: Case, reference: Reference, overrides: dict | None = None) -> Run:
    """Our plant over the reference's span, with the case's inputs held over each step at
    their value at its midpoint; sampled after every step where locks are timed (and kinks
    at them not smoothed over), else once per reference output interval, on its rows (a
    sample costs about as much as a step)."""
    values = {**case.values, **(overrides or {})}
    params = validate(values)
    plant = make_plant(params)
    names = command_names(params)
    unknown = set(case.inputs(0.0)) - set(names)
    assert not unknown, f"{case.name}: inputs {sorted(unknown)} are not commands of {names}"
    rate_hz = params["sim.step_rate"]
    shafts, clutches = values["driveline.shafts"], values["driveline.clutches"]
    springs = values.get("driveline.springs", [])
    sample_steps = 1 if case.stuck else round(reference.interval_s * rate_hz)
    samples = [plant.sample()]
    for k in range(round(reference.stop_time_s * rate_hz)):
        commands = case.inputs((k + 0.5) / rate_hz)
        plant.set_inputs(tuple(commands.get(name, 0.0) for name in names))
        plant.advance(1)
        if (k + 1) % sample_steps == 0:
            samples.append(plant.sample())
    signals = {}
    for i, name in enumerate(shafts):
        signals[f"{name}.speed"] = np.array([s.shafts[i].speed_rad_s for s in samples])
    for i, name in enumerate(clutches):
        signals[f"{name}.slip"] = np.array([s.clutches[i].slip_rad_s for s in samples])
    for i, name in enumerate(springs):
        signals[f"{name}.twist"] = np.array([s.springs[i].twist_rad for s in samples])
    locked = {name: np.array([s.clutches[i].locked for s in samples])
              for i, name in enumerate(clutches)}
    return Run(np.array([s.time_s for s in samples]), signals, locked)


# -- the comparison ------------------------------------------------------------------------

def error_percent_of_range(run: Run, signal: str, reference: np.ndarray,
                           reference_time_s: np.ndarray) -> tuple[float, float, float, float]:
    """(largest |ours - reference| as % of the reference's range, its time, our value and the
    reference value there), ours interpolated to the reference's rows."""
    ours = np.interp(reference_time_s, run.time_s, run.signals[signal])
    errors = np.abs(ours - reference)
    worst = int(np.argmax(errors))
    span = float(np.max(reference) - np.min(reference))
    return (100.0 * errors[worst] / span, float(reference_time_s[worst]), float(ours[worst]),
            float(reference[worst]))


def transitions(time_s: np.ndarray, holds: np.ndarray) -> list[tuple[float, str]]:
    """(instant, 'lock' or 'release') of every change: the first row in the new state."""
    changed = np.nonzero(holds[1:] != holds[:-1])[0] + 1
    return [(float(time_s[i]), "lock" if holds[i] else "release") for i in changed]


def timing_errors_s(ours: list[tuple[float, str]],
                    reference: list[tuple[float, str]]) -> list[float] | None:
    """Our instant minus the reference's, event by event; None unless the same events come
    in the same order."""
    if [kind for _, kind in ours] != [kind for _, kind in reference]:
        return None
    return [t - t_ref for (t, _), (t_ref, _) in zip(ours, reference, strict=True)]


@dataclass(frozen=True)
class Comparison:
    errors: dict[str, tuple[float, float, float, float]]  # error_percent_of_range's, by signal
    ours: dict[str, list[tuple[float, str]]]  # transitions, by clutch
    reference: dict[str, list[tuple[float, str]]]
    timing_tolerance_s: float


def compare(case: Case, run: Run | None = None) -> Comparison:
    """The case's run (`run`, or a new one) against its reference."""
    reference = load_reference(case.name)
    run = run or simulate(case, reference)
    time_s = reference.columns["time"]
    errors = {signal: error_percent_of_range(run, signal, expression(reference.columns),
                                             time_s)
              for signal, expression in case.signals.items()}
    ours = {name: transitions(run.time_s, run.locked[name]) for name in case.stuck}
    theirs = {name: transitions(time_s, stuck(reference.columns))
              for name, stuck in case.stuck.items()}
    return Comparison(errors, ours, theirs, max(TIMING_TOLERANCE_S, reference.interval_s))


def report(case: Case, comparison: Comparison) -> str:
    lines = [f"{case.name}:"]
    for signal, (percent, t_s, ours, theirs) in comparison.errors.items():
        lines.append(f"  {signal}: max error {percent:.3f} % of range at t = {t_s:.4f} s "
                     f"(ours {ours:.6g}, reference {theirs:.6g})")
    for name in comparison.reference:
        errors = timing_errors_s(comparison.ours[name], comparison.reference[name])
        if errors is None:
            lines.append(f"  {name}: events differ: ours {comparison.ours[name]}, "
                         f"reference {comparison.reference[name]}")
        else:
            lines.append(f"  {name}: " + ", ".join(
                f"{kind} {t_ref:.5f} s {1e3 * e:+.2f} ms" for (t_ref, kind), e
                in zip(comparison.reference[name], errors, strict=True)))
    return "\n".join(lines)


# -- the tests -----------------------------------------------------------------------------

_runs: dict[str, Run] = {}


def run_of(case: Case) -> Run:
    """Each case's run over its reference's span, once for all its tests."""
    if case.name not in _runs:
        _runs[case.name] = simulate(case, load_reference(case.name))
    return _runs[case.name]


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.name)
def test_speeds_slips_and_twists_follow_the_msl_reference_within_1_percent_of_range(case):
    comparison = compare(case, run_of(case))
    failing = [signal for signal, (percent, *_) in comparison.errors.items()
               if percent > 100.0 * SPEED_TOLERANCE]
    assert not failing, f"{failing} beyond 1 % of range\n" + report(case, comparison)


@pytest.mark.parametrize("case", [case for case in CASES if case.stuck],
                         ids=lambda case: case.name)
def test_locks_and_releases_come_at_the_msl_reference_instants(case):
    comparison = compare(case, run_of(case))
    for name, reference in comparison.reference.items():
        assert reference, f"{case.name}: the reference {name} never locks nor releases"
        errors = timing_errors_s(comparison.ours[name], reference)
        assert errors is not None and max(map(abs, errors)) <= comparison.timing_tolerance_s, (
            report(case, comparison))


@pytest.mark.parametrize("case", [case for case in CASES if case.stand_ins],
                         ids=lambda case: case.name)
def test_the_stand_in_inertia_of_a_massless_member_does_not_move_the_result(case):
    """The stand-in changes the result in proportion to its inertia (first order), so a run
    with ten times it moves every signal by nine times the stand-in's own share of the error:
    that share is at most a quarter of the tolerance."""
    reference = load_reference(case.name)
    heavier = simulate(case, reference, {
        f"shafts.{name}.inertia": 10.0 * case.values[f"shafts.{name}.inertia"]
        for name in case.stand_ins})
    run = run_of(case)
    for signal, expression in case.signals.items():
        span = np.ptp(expression(reference.columns))
        share = np.max(np.abs(heavier.signals[signal] - run.signals[signal])) / 9.0
        assert share <= 0.25 * SPEED_TOLERANCE * span, (
            f"{case.name}: the stand-in inertia accounts for {100 * share / span:.3f} % of "
            f"{signal}'s range")


def test_the_reference_load_turns_forward_so_the_quadratic_drag_maps_exactly():
    """MSL's quadratic torque keeps its sign whichever way the shaft turns (TorqueDirection
    true); ours opposes the motion: the two agree only for a load that never turns back."""
    columns = load_reference("SimpleGearShift").columns
    assert np.min(columns["load.w"]) >= 0.0
