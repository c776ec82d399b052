"""The lock / unlock decision (clutch_sim/model/clutch_mode.py) as tables of named cases.

Rules (model notes and docs/model.md):
- can hold: engaged and |tau_c| <= tau_S (the limit itself holds), or the "cannot unlock"
  fault, which holds whatever the torque or the force;
- locked: stays locked while it can hold; otherwise unlocks with slip starting where the
  unbalanced torque pushes: tau_c > tau_S means the follower needs more positive torque than
  the clutch gives, so it falls behind (w < 0, direction -1); tau_c < -tau_S gives +1;
- unlocked: locks when |w| < tolerance (strict: |w| = tolerance does not lock) and it can hold;
  otherwise the kinetic torque opposes the present slip, direction sgn(w), and at w = 0
  exactly it opposes the slip the unbalanced torque starts, -sgn(tau_c).
The zero crossing within a step is decided by the plant (ClutchPlant._step_slipping, with
can_hold at the crossing), so those cases run through the plant at the end of this file.
"""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.clutch_mode import Mode, can_hold, next_mode, sign
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import ClutchPlant, Inputs

TOL = 0.001  # rad/s, the default velocity tolerance
LIMIT = 50.0  # N m, a static limit tau_S
ABOVE = math.nextafter(LIMIT, math.inf)  # the smallest torque above the limit
INSIDE_TOL = 0.5 * TOL
ABOVE_TOL = math.nextafter(TOL, math.inf)
BELOW_TOL = math.nextafter(TOL, 0.0)

LOCKED = Mode(True, 0.0)
FORWARD = Mode(False, 1.0)  # slipping, w > 0
BACKWARD = Mode(False, -1.0)  # slipping, w < 0
FREE = Mode(False, 0.0)  # unlocked, no slip and nothing pushing it either way


def case(name, expected, *, locked, slip=0.0, engaged=True, torque=0.0, limit=LIMIT,
         stuck=False, tolerance=TOL):
    return pytest.param(locked, slip, tolerance, engaged, torque, limit, stuck, expected,
                        id=name)


NEXT_MODE_CASES = [
    # ---- locked ----
    case("locked/no torque stays locked", LOCKED, locked=True),
    case("locked/positive torque within the limit stays", LOCKED, locked=True, torque=30.0),
    case("locked/negative torque within the limit stays", LOCKED, locked=True, torque=-30.0),
    case("locked/torque exactly +limit stays", LOCKED, locked=True, torque=LIMIT),
    case("locked/torque exactly -limit stays", LOCKED, locked=True, torque=-LIMIT),
    case("locked/torque just above +limit unlocks backward", BACKWARD, locked=True,
         torque=ABOVE),
    case("locked/torque just below -limit unlocks forward", FORWARD, locked=True,
         torque=-ABOVE),
    case("locked/torque far above +limit unlocks backward", BACKWARD, locked=True,
         torque=3.0 * LIMIT),
    case("locked/torque far below -limit unlocks forward", FORWARD, locked=True,
         torque=-3.0 * LIMIT),
    case("locked/disengaged with positive torque unlocks backward", BACKWARD, locked=True,
         engaged=False, torque=10.0, limit=0.0),
    case("locked/disengaged with negative torque unlocks forward", FORWARD, locked=True,
         engaged=False, torque=-10.0, limit=0.0),
    case("locked/disengaged with no torque unlocks free", FREE, locked=True, engaged=False,
         limit=0.0),
    case("locked/disengaged keeps no limit even if one is passed", BACKWARD, locked=True,
         engaged=False, torque=10.0),
    case("locked/stuck fault holds above the limit", LOCKED, locked=True, torque=3.0 * LIMIT,
         stuck=True),
    case("locked/stuck fault holds disengaged", LOCKED, locked=True, engaged=False,
         torque=-3.0 * LIMIT, limit=0.0, stuck=True),
    # ---- unlocked, slip inside the tolerance ----
    case("slipping/w inside +tolerance locks", LOCKED, locked=False, slip=INSIDE_TOL,
         torque=20.0),
    case("slipping/w inside -tolerance locks", LOCKED, locked=False, slip=-INSIDE_TOL,
         torque=-20.0),
    case("slipping/w just below tolerance locks", LOCKED, locked=False, slip=BELOW_TOL),
    case("slipping/w exactly 0 and can hold locks", LOCKED, locked=False, slip=0.0,
         torque=-LIMIT),
    case("slipping/inside tolerance, torque exactly at the limit locks", LOCKED, locked=False,
         slip=INSIDE_TOL, torque=LIMIT),
    case("slipping/inside tolerance, torque exactly at -limit locks", LOCKED, locked=False,
         slip=-INSIDE_TOL, torque=-LIMIT),
    case("slipping/inside tolerance, torque above the limit keeps slipping forward", FORWARD,
         locked=False, slip=INSIDE_TOL, torque=ABOVE),
    case("slipping/inside tolerance, torque above the limit, w<0 keeps slipping backward",
         BACKWARD, locked=False, slip=-INSIDE_TOL, torque=-ABOVE),
    case("slipping/inside tolerance, direction follows w not the torque", BACKWARD,
         locked=False, slip=-INSIDE_TOL, torque=ABOVE),
    case("slipping/inside tolerance but disengaged does not lock", FORWARD, locked=False,
         slip=INSIDE_TOL, engaged=False, limit=0.0),
    case("slipping/inside tolerance, disengaged, limit passed anyway, does not lock", BACKWARD,
         locked=False, slip=-INSIDE_TOL, engaged=False),
    case("slipping/inside tolerance, stuck fault locks whatever the torque", LOCKED,
         locked=False, slip=INSIDE_TOL, engaged=False, torque=3.0 * LIMIT, limit=0.0,
         stuck=True),
    # ---- unlocked, slip at or outside the tolerance ----
    case("slipping/w exactly +tolerance does not lock", FORWARD, locked=False, slip=TOL),
    case("slipping/w exactly -tolerance does not lock", BACKWARD, locked=False, slip=-TOL),
    case("slipping/w just above tolerance does not lock", FORWARD, locked=False,
         slip=ABOVE_TOL),
    case("slipping/large positive w keeps slipping forward", FORWARD, locked=False,
         slip=150.0),
    case("slipping/large negative w keeps slipping backward", BACKWARD, locked=False,
         slip=-150.0, torque=-10.0),
    case("slipping/stuck fault does not lock outside the tolerance", FORWARD, locked=False,
         slip=5.0, stuck=True),
    # ---- unlocked at exactly zero slip that cannot hold ----
    case("slipping/w=0, torque above +limit starts backward", BACKWARD, locked=False,
         slip=0.0, torque=ABOVE),
    case("slipping/w=0, torque below -limit starts forward", FORWARD, locked=False, slip=0.0,
         torque=-ABOVE),
    case("slipping/w=0, disengaged with torque starts where it pushes", BACKWARD,
         locked=False, slip=0.0, engaged=False, torque=2.0, limit=0.0),
    case("slipping/w=0, disengaged with no torque stays free", FREE, locked=False, slip=0.0,
         engaged=False, limit=0.0),
]


@pytest.mark.parametrize(
    "locked, slip, tolerance, engaged, torque, limit, stuck, expected", NEXT_MODE_CASES)
def test_next_mode(locked, slip, tolerance, engaged, torque, limit, stuck, expected):
    mode = next_mode(locked, slip, tolerance, engaged, torque, limit, stuck)
    assert isinstance(mode, Mode)
    assert mode == expected
    # a locked mode has no slip direction; a slip direction is one of -1, 0, +1
    assert mode.slip_direction in (-1.0, 0.0, 1.0)
    assert not (mode.locked and mode.slip_direction != 0.0)


CAN_HOLD_CASES = [
    pytest.param(True, 0.0, LIMIT, False, True, id="engaged/no torque holds"),
    pytest.param(True, 0.5 * LIMIT, LIMIT, False, True, id="engaged/within holds"),
    pytest.param(True, LIMIT, LIMIT, False, True, id="engaged/exactly +limit holds"),
    pytest.param(True, -LIMIT, LIMIT, False, True, id="engaged/exactly -limit holds"),
    pytest.param(True, ABOVE, LIMIT, False, False, id="engaged/just above +limit slips"),
    pytest.param(True, -ABOVE, LIMIT, False, False, id="engaged/just below -limit slips"),
    pytest.param(False, 0.0, 0.0, False, False,
                 id="disengaged/zero torque and zero limit does not hold"),
    pytest.param(False, 0.0, LIMIT, False, False, id="disengaged/does not hold at any limit"),
    pytest.param(False, 10.0 * LIMIT, 0.0, True, True, id="stuck/holds disengaged, any torque"),
    pytest.param(True, -10.0 * LIMIT, LIMIT, True, True, id="stuck/holds above the limit"),
]


@pytest.mark.parametrize("engaged, torque, limit, stuck, expected", CAN_HOLD_CASES)
def test_can_hold(engaged, torque, limit, stuck, expected):
    assert can_hold(engaged, torque, limit, stuck) is expected


@pytest.mark.parametrize("value, expected", [
    pytest.param(3.0, 1.0, id="positive"), pytest.param(-1e-300, -1.0, id="tiny negative"),
    pytest.param(0.0, 0.0, id="zero"), pytest.param(-0.0, 0.0, id="negative zero"),
])
def test_sign(value, expected):
    assert sign(value) == expected


# ---- Through the plant: the zero crossing within a step, and what "engaged" means ----

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
JB, JF = 0.1, 0.2  # the default inertias
DT = 1.0e-4  # the default 10 kHz step


def plant_with(base_speed, follower_speed, **values) -> ClutchPlant:
    return ClutchPlant(validate({"initial.base_speed": base_speed,
                                 "initial.follower_speed": follower_speed, **values}))


@pytest.mark.parametrize("w0", [pytest.param(-0.05, id="w<0"), pytest.param(0.05, id="w>0")])
def test_slip_crossing_zero_within_a_step_locks_at_the_momentum_speed(w0):
    """|w0| = 0.05 rad/s is 50 tolerances, but the kinetic torque tau_K = 0.3 * 1000 N * r
    changes the slip by tau_K (1/JB + 1/JF) dt = 0.137 rad/s in one step, so it crosses zero
    within the first step. No external torque: tau_c = 0 can be held. The step splits at the
    crossing: the shafts lock at (JB wB + JF wF) / (JB + JF) (free shafts, so that speed holds),
    and all the relative kinetic energy J_B J_F / (J_B + J_F) w0^2 / 2 becomes heat."""
    tau_k = 0.3 * 1000.0 * RADIUS_M
    assert tau_k * (1 / JB + 1 / JF) * DT > 2 * abs(w0)  # crosses within the step
    plant = plant_with(20.0, 20.0 + w0)
    plant.set_inputs(Inputs(normal_force_n=1000.0))
    assert not plant.sample().locked
    plant.advance(1)
    sample = plant.sample()
    assert sample.locked
    common = (JB * 20.0 + JF * (20.0 + w0)) / (JB + JF)
    assert sample.base_speed_rad_s == sample.follower_speed_rad_s
    assert sample.base_speed_rad_s == pytest.approx(common, rel=1e-13)
    assert sample.heat_j == pytest.approx(0.5 * JB * JF / (JB + JF) * w0**2, rel=1e-9)


def test_slip_crossing_zero_without_being_able_to_hold_keeps_slipping():
    """As above with w0 = +0.05, but a drive torque of 300 N m: locked, the follower would
    need tau_c = JF * 300 / (JB + JF) = 200 N m > tau_S = 0.35 * 1000 * r = 107 N m. The slip
    crosses zero within the step (the drive adds 300 / JB * dt = 0.3 rad/s to the base), the
    clutch cannot hold, so it does not lock and then slips backward (w < 0), as a locked clutch
    with that torque would unlock (-sgn(tau_c))."""
    static_nm = 0.35 * 1000.0 * RADIUS_M
    assert JF * 300.0 / (JB + JF) > static_nm
    plant = plant_with(20.0, 20.05)
    plant.set_inputs(Inputs(normal_force_n=1000.0, drive_torque_nm=300.0))
    plant.advance(1)
    assert not plant.locked
    assert plant.sample().slip_rad_s < -TOL
    plant.advance(100)
    sample = plant.sample()
    assert not sample.locked and sample.slip_rad_s < 0.0
    assert sample.clutch_torque_nm == pytest.approx(0.3 * 1000.0 * RADIUS_M, rel=1e-12)


@pytest.mark.parametrize("force_n, locks", [
    pytest.param(0.0, False, id="no force"),
    pytest.param(10.0, False, id="exactly at the threshold"),
    pytest.param(math.nextafter(10.0, math.inf), True, id="just above the threshold"),
    pytest.param(10.5, True, id="above the threshold"),
])
def test_slip_inside_the_tolerance_locks_only_above_the_force_threshold(force_n, locks):
    """w = 0.0005 rad/s < tolerance, no external torque (tau_c = 0). At or below
    threshold_force = 10 N the clutch is not engaged (no friction at all) and cannot lock: the
    free shafts keep their speeds. Above it, it locks at the first step."""
    plant = plant_with(0.0, INSIDE_TOL, **{"friction.threshold_force": 10.0})
    plant.set_inputs(Inputs(normal_force_n=force_n))
    assert plant.sample().engaged is locks
    plant.advance(10)
    sample = plant.sample()
    assert sample.locked is locks
    if not locks:
        assert (sample.base_speed_rad_s, sample.follower_speed_rad_s) == (0.0, INSIDE_TOL)


def test_slip_exactly_at_the_tolerance_waits_one_step():
    """w = 0.001 rad/s = tolerance exactly does not lock (|w| < tolerance is strict). With
    FN = 2 N the kinetic torque lowers the slip by 0.3 * 2 * r * (1/JB + 1/JF) * dt
    = 2.7e-4 rad/s per step: inside the tolerance (and not across zero) after one step, so it
    locks at the second decision."""
    drop = 0.3 * 2.0 * RADIUS_M * (1 / JB + 1 / JF) * DT
    assert 0.0 < drop < TOL
    plant = plant_with(0.0, TOL)
    plant.set_inputs(Inputs(normal_force_n=2.0))
    assert plant.sample().slip_rad_s == TOL
    plant.advance(1)
    sample = plant.sample()
    assert not sample.locked
    assert sample.slip_rad_s == pytest.approx(TOL - drop, rel=1e-9)
    plant.advance(1)
    assert plant.locked
