"""The shipped transmissions of config/drivelines/ (planetary_two_speed.yaml,
freewheel_upshift.yaml, launch_shuffle.yaml), each run headless with its own scenario through
the library and held to what it is there to show, from closed forms: the two-speed's
brake-to-clutch handover, the freewheel letting go in the upshift with no command to it, the
launch's shuffle at the linearised driveline's natural frequency."""

import functools
import math

import numpy as np
import pytest

from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import load_scenario
from support import CONFIG

# Each shipped transmission and the scenario written for it.
SHIPPED = {"planetary_two_speed": "planetary_two_speed_upshift",
           "freewheel_upshift": "freewheel_upshift", "launch_shuffle": "launch_shuffle"}


class Run:
    """A shipped driveline's headless run with its scenario: its outputs by name."""

    def __init__(self, driveline: str):
        self.params = load_params(CONFIG / "drivelines" / f"{driveline}.yaml")
        self.scenario = load_scenario(CONFIG / "drivelines" / "scenarios"
                                      / f"{SHIPPED[driveline]}.yaml")
        self.samples = []
        run_scenario(self.params, self.scenario, lambda tick: self.samples.append(tick.sample))
        self.driveline = self.params.driveline
        self.times_s = np.array([sample.time_s for sample in self.samples])

    def speed(self, shaft: str) -> np.ndarray:
        index = [s.name for s in self.driveline.shafts].index(shaft)
        return np.array([sample.shafts[index].speed_rad_s for sample in self.samples])

    def clutch(self, clutch: str, field: str) -> np.ndarray:
        index = [c.name for c in self.driveline.clutches].index(clutch)
        return np.array([getattr(sample.clutches[index], field) for sample in self.samples])

    def spring_torque_nm(self, spring: str) -> np.ndarray:
        index = [s.name for s in self.driveline.springs].index(spring)
        return np.array([sample.springs[index].torque_nm for sample in self.samples])


@functools.cache
def shipped_run(driveline: str) -> Run:
    return Run(driveline)


def first(condition: np.ndarray) -> int:
    """The index of the first true element (there must be one)."""
    assert condition.any()
    return int(np.argmax(condition))


@pytest.mark.parametrize("driveline", SHIPPED)
def test_each_shipped_transmission_validates_and_runs_its_scenario_to_the_end(driveline):
    run = shipped_run(driveline)
    assert run.scenario.params_path.resolve() == (CONFIG / "drivelines"
                                                  / f"{driveline}.yaml").resolve()
    publish_rate_hz = run.params["sim.publish_rate"]
    assert len(run.samples) == round(run.scenario.duration_s * publish_rate_hz) + 1
    names = ([s.name for s in run.driveline.shafts], [c.name for c in run.driveline.clutches],
             [s.name for s in run.driveline.springs])
    for sample in run.samples:
        for name, value in sample.named_values(*names):
            assert math.isfinite(value), (sample.time_s, name)


def test_the_two_speed_launches_in_low_on_the_brake_and_hands_over_to_direct_drive():
    run = shipped_run("planetary_two_speed")
    [planetary], [final] = run.driveline.planetaries, run.driveline.gears
    sun, ring, carrier = (run.speed(name) for name in planetary.members)
    wheel = run.speed(final.follower)
    b_low, c_high = run.clutch("b_low", "locked"), run.clutch("c_high", "locked")
    handover = first(run.clutch("c_high", "engaged"))
    # Low: the brake holds the ring at rest from the first step until the handover.
    assert b_low[1:handover].all() and not c_high[:handover].any()
    low = slice(1, handover)
    assert np.all(ring[low] == 0.0)
    assert sun[handover] > 50.0  # launched
    np.testing.assert_allclose(carrier[low], sun[low] / (1.0 + planetary.ratio), rtol=1e-6)
    np.testing.assert_allclose(wheel[low], carrier[low] / final.ratio, rtol=1e-9)
    # The handover: the brake lets go, the ring runs up while c_high slips, then it locks.
    released, locked = first(~b_low[handover:]) + handover, first(c_high)
    assert handover <= released < locked
    assert not b_low[released:].any() and c_high[locked:].all()
    assert ring[locked] > 0.5 * sun[handover] / (1.0 + planetary.ratio)
    # High: direct drive, every member of the set at one speed; the brake released.
    for member in (ring, carrier):
        np.testing.assert_allclose(member[locked:], sun[locked:], rtol=1e-9)
    np.testing.assert_allclose(wheel[locked:], carrier[locked:] / final.ratio, rtol=1e-9)
    assert run.clutch("b_low", "normal_force_n")[-1] == 0.0
    assert not run.clutch("b_low", "engaged")[-1]


def test_the_freewheel_holds_the_low_gear_and_lets_go_by_itself_in_the_upshift():
    run = shipped_run("freewheel_upshift")
    assert not [name for name in run.scenario.profiles if name.startswith("f_low/")]
    [planetary] = run.driveline.planetaries
    sun, ring, carrier = (run.speed(name) for name in planetary.members)
    slip = run.clutch("f_low", "slip_rad_s")
    freewheel, c_high = run.clutch("f_low", "locked"), run.clutch("c_high", "locked")
    assert not run.clutch("f_low", "engaged").any()  # a plain freewheel throughout
    assert np.all(slip >= 0.0)
    np.testing.assert_array_equal(slip, ring)  # ground, the base, stands still
    # Low: the freewheel takes the ring's reaction from the first push of the sun on.
    upshift = first(run.clutch("c_high", "engaged"))
    low = slice(first(sun > 0.0), upshift)
    assert freewheel[low].all() and sun[upshift] > 50.0
    np.testing.assert_allclose(carrier[low], sun[low] / (1.0 + planetary.ratio), rtol=1e-6)
    # The upshift: c_high drags the ring forward, the freewheel overruns, c_high locks.
    released, locked = first(~freewheel[upshift:]) + upshift, first(c_high)
    assert upshift <= released < locked and c_high[locked:].all()
    overrunning = slice(released, None)
    assert not freewheel[overrunning].any() and np.all(slip[overrunning] > 0.0)
    assert np.all(np.abs(run.clutch("f_low", "clutch_torque_nm")[overrunning]) <= 1e-9)
    for member in (ring, carrier):
        np.testing.assert_allclose(member[locked:], sun[locked:], rtol=1e-9)


def locked_shuffle_mode(run: Run, mean_wheel_speed_rad_s: float) -> complex:
    """The oscillating eigenvalue (1/s) of the launch driveline, clutch locked, linearised
    about the mean wheel speed: the engine side reflected through the gear to the axle
    (J n^2, damping n^2) against the wheel on the halfshaft, the quadratic drag as the damping
    2 q |w| it has there."""
    shafts = {shaft.name: shaft for shaft in run.driveline.shafts}
    [clutch], [gear], [spring] = (run.driveline.clutches, run.driveline.gears,
                                  run.driveline.springs)
    engine_side = (shafts[clutch.base], shafts[clutch.follower])
    axle, wheel = shafts[spring.base], shafts[spring.follower]
    assert gear.base == clutch.follower and gear.follower == axle.name
    inertia = np.diag([
        sum(s.inertia_kg_m2 for s in engine_side) * gear.ratio ** 2 + axle.inertia_kg_m2,
        wheel.inertia_kg_m2])
    twist = np.array([[1.0, -1.0], [-1.0, 1.0]])
    damping = spring.damping_nm_s_rad * twist + np.diag([
        sum(s.damping_nm_s_rad for s in engine_side) * gear.ratio ** 2 + axle.damping_nm_s_rad,
        wheel.damping_nm_s_rad
        + 2.0 * wheel.quadratic_drag_nm_s2_rad2 * abs(mean_wheel_speed_rad_s)])
    stiffness = spring.stiffness_nm_rad * twist
    state = np.block([[np.zeros((2, 2)), np.eye(2)],
                      [-np.linalg.solve(inertia, stiffness), -np.linalg.solve(inertia, damping)]])
    eigenvalues = np.linalg.eigvals(state)
    return complex(eigenvalues[np.argmax(eigenvalues.imag)])


def test_the_launch_shuffles_on_the_halfshaft_at_its_natural_frequency_and_dies_out():
    run = shipped_run("launch_shuffle")
    locked = run.clutch("c", "locked")
    lock = first(locked)
    assert locked[lock:].all()  # the clutch holds through the shuffle
    times_s, torque_nm = run.times_s[lock:], run.spring_torque_nm("halfshaft")[lock:]
    # The oscillation about the slowly rising mean torque (the car speeding up).
    swing_nm = torque_nm - np.polyval(np.polyfit(times_s, torque_nm, 2), times_s)
    crossing = np.flatnonzero(np.sign(swing_nm[1:]) != np.sign(swing_nm[:-1]))
    crossing_times_s = times_s[crossing] - swing_nm[crossing] * (
        times_s[crossing + 1] - times_s[crossing]) / (swing_nm[crossing + 1] - swing_nm[crossing])
    assert len(crossing_times_s) >= 8
    frequency_hz = (len(crossing_times_s) - 1) / (2.0 * (crossing_times_s[-1]
                                                         - crossing_times_s[0]))
    mode = locked_shuffle_mode(run, float(np.mean(run.speed("wheel")[lock:])))
    assert 1.0 < mode.imag / (2.0 * math.pi) < 10.0  # shuffle: a few Hz
    assert frequency_hz == pytest.approx(mode.imag / (2.0 * math.pi), rel=0.1)
    # Each half swing's peak, decaying at the mode's rate exp(Re(lambda) t).
    halves = list(zip(crossing[:-1], crossing[1:], strict=True))
    peaks_nm = np.array([np.abs(swing_nm[a:b + 1]).max() for a, b in halves])
    peak_times_s = np.array([times_s[a + np.abs(swing_nm[a:b + 1]).argmax()] for a, b in halves])
    assert peaks_nm[0] > 500.0 and peaks_nm[-1] < 0.5 * peaks_nm[0]
    decay_rate_per_s = np.polyfit(peak_times_s, np.log(peaks_nm), 1)[0]
    assert decay_rate_per_s == pytest.approx(mode.real, rel=0.2)
