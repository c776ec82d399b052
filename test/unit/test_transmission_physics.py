"""Transmission physics against closed forms: a planetary gear set with one member held, a
brake holding and slipping, a freewheel taking over when a clutch opens, a torsional spring's
energy and natural frequency, the quadratic drag's coast-down, the energy balance of a run
through locks and releases, the general solver against the rigid-groups solver, and order
independence. Every plant runs at the shipped step (sim.step_rate 10 kHz) on the default
cone and fixed friction (static 0.35, kinetic 0.30)."""

import math

import pytest
from test_driveline_physics import (
    KK,
    KS,
    R_EFF_M,
    chain,
    dct,
    force_for_static_limit,
    kinetic_energy_j,
)

from clutch_sim.config.parameters import validate
from clutch_sim.model.driveline import DrivelinePlant, command_names, make_plant
from clutch_sim.model.transmission import TransmissionPlant

STEP_S = 1e-4  # the default sim.step_rate, 10 kHz
RATIO = 1.5  # ring teeth / sun teeth
INERTIA = {"sun": 0.3, "ring": 0.02, "carrier": 0.05}  # kg m^2, the issue's gear set


def set_commands(plant, commands: dict[str, float]) -> None:
    """The plant's inputs by name (`<clutch>/normal_force`, `<shaft>/torque`); the rest 0."""
    names = command_names(plant.params)
    assert set(commands) <= set(names), set(commands) - set(names)
    plant.set_inputs(tuple(float(commands.get(name, 0.0)) for name in names))


def run(plant, steps: int, commands: dict[str, float]) -> list:
    """The sample after each of `steps` steps under these commands."""
    set_commands(plant, commands)
    samples = []
    for _ in range(steps):
        plant.advance(1)
        samples.append(plant.sample())
    return samples


def by_name(names: list[str], items) -> dict:
    return dict(zip(names, items, strict=True))


def gear_set(**changes) -> dict:
    """The issue's planetary gear set (sun, ring, carrier; ratio 1.5), free, at rest."""
    return {"driveline.shafts": list(INERTIA), "driveline.planetaries": ["p1"],
            **{f"shafts.{name}.inertia": j for name, j in INERTIA.items()},
            "planetaries.p1.sun": "sun", "planetaries.p1.ring": "ring",
            "planetaries.p1.carrier": "carrier", "planetaries.p1.ratio": RATIO, **changes}


# -- planetary gear set --------------------------------------------------------------------

# The carrier's speed per unit speed of the driven member, the third one held:
# w_sun + ratio w_ring = (1 + ratio) w_carrier.
CARRIER_FACTOR = {"sun": 1.0 / (1.0 + RATIO), "ring": RATIO / (1.0 + RATIO)}
TORQUE_SHARE = {"sun": 1.0, "ring": RATIO, "carrier": -(1.0 + RATIO)}


@pytest.mark.parametrize("held", ["ring", "sun"])
@pytest.mark.parametrize("held_as", ["base", "follower"])
def test_a_planetary_with_one_member_braked_turns_at_its_closed_form_ratio(held, held_as):
    """One of sun and ring held by a locked brake (ground on the other side), the other
    (driven, d) under torque T_d, the carrier under T_c. With the held member at rest the
    set has one degree of freedom q = w_d, w_c = f q (f = 1 / (1 + ratio) for the sun
    driven, ratio / (1 + ratio) for the ring): carrier = sun / (1 + ratio), or ring /
    carrier = (1 + ratio) / ratio. Lagrange: (J_d + f^2 J_c) q' = T_d + f T_c, from the
    start speed exactly (no damping, constant torques: backward Euler is exact). The
    planetary's torques on sun, ring and carrier stand 1 : ratio : -(1 + ratio): read from
    the driven and carrier shafts' efforts (J a - T) and, on the held member at rest, the
    brake's torque on it (the opposite of the planetary's). Tolerances: rounding over 1,000
    additions (1e-12)."""
    driven = "sun" if held == "ring" else "ring"
    factor = CARRIER_FACTOR[driven]
    start_rad_s, driven_nm, carrier_nm = 100.0, 40.0, -10.0
    ends = (held, "ground") if held_as == "base" else ("ground", held)
    plant = make_plant(validate(gear_set(**{
        "driveline.clutches": ["b"], "clutches.b.base": ends[0],
        "clutches.b.follower": ends[1], "clutches.b.initial.locked": True,
        f"shafts.{driven}.initial_speed": start_rad_s,
        "shafts.carrier.initial_speed": factor * start_rad_s})))
    assert isinstance(plant, TransmissionPlant)
    samples = run(plant, 1000, {"b/normal_force": force_for_static_limit(500.0),
                                f"{driven}/torque": driven_nm, "carrier/torque": carrier_nm})
    acceleration = ((driven_nm + factor * carrier_nm)
                    / (INERTIA[driven] + factor ** 2 * INERTIA["carrier"]))
    for n, sample in enumerate(samples, start=1):
        shafts = by_name(plant.shaft_names, sample.shafts)
        (brake,) = sample.clutches
        assert brake.locked and brake.slip_rad_s == 0.0
        assert shafts[held].speed_rad_s == 0.0
        driven_rad_s = shafts[driven].speed_rad_s
        assert driven_rad_s == pytest.approx(start_rad_s + acceleration * n * STEP_S,
                                             rel=1e-12)
        assert shafts["carrier"].speed_rad_s == pytest.approx(factor * driven_rad_s, rel=1e-12)
    brake_on_held_nm = -brake.clutch_torque_nm if held_as == "base" else brake.clutch_torque_nm
    planetary_nm = {driven: shafts[driven].effort_nm, "carrier": shafts["carrier"].effort_nm,
                    held: -brake_on_held_nm}
    assert shafts[held].effort_nm == pytest.approx(0.0, abs=1e-12 * abs(brake_on_held_nm))
    assert planetary_nm[driven] == pytest.approx(
        INERTIA[driven] * acceleration - driven_nm, rel=1e-12)
    unit_nm = planetary_nm["sun"]
    for member, share in TORQUE_SHARE.items():
        assert planetary_nm[member] == pytest.approx(share * unit_nm, rel=1e-12), member


# -- brake ---------------------------------------------------------------------------------

def braked_shaft(**changes) -> dict:
    """One shaft (0.5 kg m^2) and a brake b on it (shaft as base, ground as follower)."""
    return {"driveline.shafts": ["s"], "driveline.clutches": ["b"], "shafts.s.inertia": 0.5,
            "clutches.b.base": "s", "clutches.b.follower": "ground", **changes}


def test_a_brake_holds_below_its_static_limit_and_slips_above_it():
    """A locked brake of static limit S = 20 N m on a shaft at rest under T: for |T| <= S
    the shaft stays at zero speed and angle and the brake's torque is T exactly, both ways
    (its torque on the shaft, its base, is -clutch_torque and balances T; nothing else
    acts). For T = 25 N m > S it breaks away at once and slips at its kinetic torque
    K = S kK / kS: the shaft accelerates at (T - K) / J, w_n = n h (T - K) / J (rounding
    over 1,000 steps: 1e-12), the brake heating at K x the angle turned."""
    plant = make_plant(validate(braked_shaft(**{"clutches.b.initial.locked": True})))
    static_nm = 20.0
    force_n = force_for_static_limit(static_nm)
    for torque_nm in (15.0, -15.0, static_nm):
        for sample in run(plant, 500, {"b/normal_force": force_n, "s/torque": torque_nm}):
            (shaft,), (brake,) = sample.shafts, sample.clutches
            assert (shaft.speed_rad_s, shaft.angle_rad, brake.slip_rad_s) == (0.0, 0.0, 0.0)
            assert brake.locked and brake.clutch_torque_nm == torque_nm
            assert brake.heat_j == 0.0
    torque_nm, kinetic_nm = 25.0, static_nm * KK / KS
    samples = run(plant, 1000, {"b/normal_force": force_n, "s/torque": torque_nm})
    for n, sample in enumerate(samples, start=1):
        (shaft,), (brake,) = sample.shafts, sample.clutches
        assert not brake.locked
        assert shaft.speed_rad_s == pytest.approx(n * STEP_S * (torque_nm - kinetic_nm) / 0.5,
                                                  rel=1e-12)
        assert brake.slip_rad_s == -shaft.speed_rad_s  # ground's 0 - the shaft's speed
        assert brake.clutch_torque_nm == pytest.approx(kinetic_nm, rel=1e-12)  # on ground
    assert brake.heat_j == pytest.approx(kinetic_nm * shaft.angle_rad, rel=1e-12)


def test_a_slipping_brake_stops_a_shaft_at_its_closed_form_time_and_then_holds_it():
    """A shaft at w0 = 50.017 rad/s under T = 5 N m, a brake of kinetic torque K = 30 N m
    (static 35): it decelerates at (K - T) / J = 50 rad/s^2, w_n = w0 - 50 n h, and stops at
    t* = w0 J / (K - T) = 1.00034 s, within step 10004. There the step is split and the
    brake locks at zero speed: the angle turned is w0^2 J / (2 (K - T)) (trapezoidal angles
    are exact for a speed linear in time, the split included; 1e-9), the heat K x that angle
    (the kinetic energy and T's work). Then it holds: T < S, at rest, torque T. The speeds
    before it: to 1e-12 of w0 (rounding of 10,000 subtractions, absolute as it adds up)."""
    w0_rad_s, inertia, torque_nm, kinetic_nm = 50.017, 0.5, 5.0, 30.0
    plant = make_plant(validate(braked_shaft(**{"shafts.s.initial_speed": w0_rad_s})))
    samples = run(plant, 11000, {"b/normal_force": kinetic_nm / (KK * R_EFF_M),
                                 "s/torque": torque_nm})
    deceleration = (kinetic_nm - torque_nm) / inertia
    stop_step = math.ceil(w0_rad_s / deceleration / STEP_S)
    assert stop_step == 10004
    for n, sample in enumerate(samples[:stop_step - 1], start=1):
        (shaft,), (brake,) = sample.shafts, sample.clutches
        assert not brake.locked
        assert shaft.speed_rad_s == pytest.approx(w0_rad_s - deceleration * n * STEP_S,
                                                  abs=1e-12 * w0_rad_s)
    stop_angle_rad = w0_rad_s ** 2 / (2.0 * deceleration)
    for sample in samples[stop_step - 1:]:
        (shaft,), (brake,) = sample.shafts, sample.clutches
        assert brake.locked and shaft.speed_rad_s == 0.0
        assert shaft.angle_rad == pytest.approx(stop_angle_rad, rel=1e-9)
        assert brake.clutch_torque_nm == torque_nm
        assert brake.heat_j == pytest.approx(kinetic_nm * stop_angle_rad, rel=1e-9)


# -- one-way clutch ------------------------------------------------------------------------

def test_a_freewheel_takes_over_when_the_clutch_opens_and_overruns_when_it_closes():
    """The freewheel upshift in reverse and back. The gear set with c_high (sun to ring) and
    the freewheel f (ground to ring: its slip is the ring's speed), never engaged.

    1. c_high locked: direct drive, everything at one speed, f overrunning.
    2. c_high opens under T_s = 50, T_c = -10 N m: the set has two degrees of freedom and
       the planetary's torque on the sun, tau, solves the constraint with J a = T + shares:
       tau (1/J_s + ratio^2/J_r + (1 + ratio)^2/J_c) = -T_s/J_s + (1 + ratio) T_c/J_c;
       the ring decelerates at ratio tau / J_r < 0 and reaches zero at t* = w_r / |a_r|.
    3. f locks there, at zero slip, and holds the ring at rest: first gear, sun =
       (1 + ratio) carrier accelerating at (T_s + T_c / (1 + ratio)) / (J_s + J_c / (1 +
       ratio)^2); f carries -ratio tau_1 with tau_1 = J_s a_s - T_s.
    4. c_high closes (kinetic 60 N m): its torque drags the ring forward, f's torque would
       have to turn negative, so it lets go at once and overruns until c_high locks.

    At every step f's slip is never negative, it is locked exactly while it holds (from
    the step containing t* to the upshift), and never engaged. Tolerances: rounding (1e-9),
    the lock's momentum merge at a zero slip changing no speed beyond it."""
    j_s, j_r, j_c = INERTIA["sun"], INERTIA["ring"], INERTIA["carrier"]
    sun_nm, carrier_nm, start_rad_s = 50.0, -10.0, 20.0
    plant = make_plant(validate(gear_set(**{
        "driveline.clutches": ["f", "c_high"], "clutches.f.base": "ground",
        "clutches.f.follower": "ring", "clutches.f.one_way": True,
        "clutches.c_high.base": "sun", "clutches.c_high.follower": "ring",
        "clutches.c_high.initial.locked": True,
        **{f"shafts.{name}.initial_speed": start_rad_s for name in INERTIA}})))
    torques = {"sun/torque": sun_nm, "carrier/torque": carrier_nm}
    direct = run(plant, 500, {**torques, "c_high/normal_force": force_for_static_limit(200.0)})
    direct_rad_s = start_rad_s + 500 * STEP_S * (sun_nm + carrier_nm) / sum(INERTIA.values())
    for sample in direct:
        assert sample.clutches[1].locked
    assert [s.speed_rad_s for s in direct[-1].shafts] == pytest.approx([direct_rad_s] * 3,
                                                                       rel=1e-12)
    tau = ((-sun_nm / j_s + (1.0 + RATIO) * carrier_nm / j_c)
           / (1.0 / j_s + RATIO ** 2 / j_r + (1.0 + RATIO) ** 2 / j_c))
    ring_acceleration, sun_acceleration = RATIO * tau / j_r, (sun_nm + tau) / j_s
    stop_s = direct_rad_s / -ring_acceleration
    lock_step = math.ceil(stop_s / STEP_S)
    assert 0.01 < stop_s / STEP_S % 1.0 < 0.99  # no rounding can move the lock a step
    reflected = j_s + j_c / (1.0 + RATIO) ** 2
    low_acceleration = (sun_nm + carrier_nm / (1.0 + RATIO)) / reflected
    holding_nm = -RATIO * (j_s * low_acceleration - sun_nm)
    opened = run(plant, lock_step + 1000, torques)
    for n, sample in enumerate(opened, start=1):
        shafts = by_name(plant.shaft_names, sample.shafts)
        freewheel, clutch = sample.clutches
        assert not clutch.locked
        assert freewheel.locked == (n >= lock_step), n
        if n < lock_step:
            assert shafts["ring"].speed_rad_s == pytest.approx(
                direct_rad_s + ring_acceleration * n * STEP_S, rel=1e-9)
            continue
        low_rad_s = (direct_rad_s + sun_acceleration * stop_s
                     + low_acceleration * (n * STEP_S - stop_s))
        assert shafts["ring"].speed_rad_s == 0.0 and freewheel.slip_rad_s == 0.0
        assert shafts["sun"].speed_rad_s == pytest.approx(low_rad_s, rel=1e-9)
        assert shafts["carrier"].speed_rad_s == pytest.approx(low_rad_s / (1.0 + RATIO),
                                                              rel=1e-9)
        assert freewheel.clutch_torque_nm == pytest.approx(holding_nm, rel=1e-9)
    assert opened[-1].clutches[0].heat_j <= 1e-12  # it locked at zero slip
    upshift = run(plant, 5000, {**torques, "c_high/normal_force": 60.0 / (KK * R_EFF_M)})
    assert not upshift[0].clutches[0].locked  # let go at once
    assert upshift[-1].clutches[1].locked  # direct drive again
    for sample in direct + opened + upshift:
        freewheel = sample.clutches[0]
        assert freewheel.slip_rad_s >= 0.0 and not freewheel.engaged
        assert freewheel.slip_rad_s == by_name(plant.shaft_names, sample.shafts)[
            "ring"].speed_rad_s
    assert not any(s.clutches[0].locked for s in upshift)
    assert all(s.clutches[0].slip_rad_s > 0.0 for s in upshift)


# -- torsional spring ----------------------------------------------------------------------

J_A, J_B = 0.1, 0.3  # kg m^2
SPRING_OMEGA = 2.0 * math.pi * 10000.0 / 100.0  # rad/s: sim.step_rate / 100, in Hz
SPRING_K = SPRING_OMEGA ** 2 / (1.0 / J_A + 1.0 / J_B)  # N m/rad


def two_shafts_on_a_spring(damping: float) -> dict:
    """a -spring s-> b, free, twisted 0.01 rad at start, no net momentum (J_A 3 = J_B 1)."""
    return {"driveline.shafts": ["a", "b"], "driveline.springs": ["s"],
            "shafts.a.inertia": J_A, "shafts.a.initial_speed": 3.0,
            "shafts.b.inertia": J_B, "shafts.b.initial_speed": -1.0,
            "springs.s.base": "a", "springs.s.follower": "b", "springs.s.stiffness": SPRING_K,
            "springs.s.damping": damping, "springs.s.initial_twist": 0.01}


def mechanical_energy_j(sample) -> float:
    (a, b), (spring,) = sample.shafts, sample.springs
    return (0.5 * (J_A * a.speed_rad_s ** 2 + J_B * b.speed_rad_s ** 2)
            + 0.5 * SPRING_K * spring.twist_rad ** 2)


def test_an_undamped_spring_keeps_its_energy_and_rings_at_its_natural_frequency():
    """Two free shafts on an undamped spring at f = sim.step_rate / 100 (100 Hz): over 10 s
    (1,000 periods) the mechanical energy stays within 0.1 % at every step (the issue's
    bound; implicit midpoint keeps a linear network's energy to rounding), and the period,
    from the twist's zero crossings (linearly interpolated) over the whole run, is within
    0.5 % of 2 pi / sqrt(k (1/J_a + 1/J_b)) (implicit midpoint's phase error is
    (omega h)^2 / 12 = 0.03 %). At every step the twist is phi_b - phi_a + the initial twist
    (1e-12 rad: the two sums accumulate the same increments differently) and the torque on
    the follower -k twist."""
    plant = make_plant(validate(two_shafts_on_a_spring(0.0)))
    start_j = mechanical_energy_j(plant.sample())
    samples = run(plant, 100000, {})
    crossings_s = []
    previous_twist = 0.01
    for n, sample in enumerate(samples, start=1):
        (a, b), (spring,) = sample.shafts, sample.springs
        assert mechanical_energy_j(sample) == pytest.approx(start_j, rel=1e-3), n
        assert spring.twist_rad == pytest.approx(b.angle_rad - a.angle_rad + 0.01, abs=1e-12)
        assert spring.torque_nm == pytest.approx(-SPRING_K * spring.twist_rad, rel=1e-12)
        assert spring.dissipated_j == 0.0
        if (previous_twist > 0.0) != (spring.twist_rad > 0.0):
            fraction = previous_twist / (previous_twist - spring.twist_rad)
            crossings_s.append((n - 1 + fraction) * STEP_S)
        previous_twist = spring.twist_rad
    assert len(crossings_s) == 2000
    period_s = 2.0 * (crossings_s[-1] - crossings_s[0]) / (len(crossings_s) - 1)
    assert period_s == pytest.approx(2.0 * math.pi / SPRING_OMEGA, rel=5e-3)


def test_a_damped_spring_never_gains_energy_and_its_damping_dissipates_what_is_lost():
    """The same pair with damping c = 2 N m s/rad (about 4 % of critical): the mechanical
    energy never increases from one step to the next (beyond the rounding of its three
    terms, 1e-13 of it), what it lost is the spring's dissipated energy (1e-9), and the
    torque on the follower is -(k twist + c (w_b - w_a))."""
    damping = 2.0
    plant = make_plant(validate(two_shafts_on_a_spring(damping)))
    start_j = previous_j = mechanical_energy_j(plant.sample())
    for sample in run(plant, 20000, {}):
        (a, b), (spring,) = sample.shafts, sample.springs
        energy_j = mechanical_energy_j(sample)
        assert energy_j <= previous_j * (1.0 + 1e-13)
        previous_j = energy_j
        assert spring.dissipated_j == pytest.approx(start_j - energy_j, rel=1e-9, abs=1e-12)
        twist_rate = b.speed_rad_s - a.speed_rad_s
        assert spring.torque_nm == pytest.approx(
            -(SPRING_K * spring.twist_rad + damping * twist_rate), rel=1e-9, abs=1e-9)
    assert energy_j < 0.01 * start_j  # 2 s: it has rung down


# -- quadratic drag ------------------------------------------------------------------------

@pytest.mark.parametrize("w0_rad_s", [200.0, -200.0])
def test_quadratic_drag_coasts_a_shaft_down_as_the_closed_form(w0_rad_s):
    """A free shaft (J = 1.5, q = 0.02, an open brake) coasting from w0: J w' = -q w |w|,
    so w(t) = w0 / (1 + q |w0| t / J), within 1e-4 relative at the default step (the
    issue's bound; the linearised backward Euler step happens to be exact in 1 / w). Its
    dissipated energy is the kinetic energy lost (1e-9: the drag's work over the mean
    speed is exactly that)."""
    inertia, drag = 1.5, 0.02
    plant = make_plant(validate(braked_shaft(**{
        "shafts.s.inertia": inertia, "shafts.s.quadratic_drag": drag,
        "shafts.s.initial_speed": w0_rad_s})))
    samples = run(plant, 20000, {})
    for n, sample in enumerate(samples, start=1):
        (shaft,) = sample.shafts
        t_s = n * STEP_S
        assert shaft.speed_rad_s == pytest.approx(
            w0_rad_s / (1.0 + drag * abs(w0_rad_s) * t_s / inertia), rel=1e-4), n
        lost_j = 0.5 * inertia * (w0_rad_s ** 2 - shaft.speed_rad_s ** 2)
        assert shaft.dissipated_j == pytest.approx(lost_j, rel=1e-9)
    assert abs(samples[-1].shafts[0].speed_rad_s) < 0.2 * abs(w0_rad_s)


# -- energy balance ------------------------------------------------------------------------

def issue_transmission(**changes) -> dict:
    """The issue's example: sun, ring, carrier and wheel; p1; the brake b_low (ring to
    ground) and c_high (sun to ring); the halfshaft spring (carrier to wheel); quadratic
    drag on the wheel; with shaft damping and the clutches' viscous drag. In first gear
    at the start (b_low locked)."""
    return {
        "driveline.shafts": ["sun", "ring", "carrier", "wheel"],
        "driveline.clutches": ["c_high", "b_low"], "driveline.planetaries": ["p1"],
        "driveline.springs": ["halfshaft"],
        "shafts.sun.inertia": 0.3, "shafts.sun.damping": 0.01, "shafts.sun.initial_speed": 50.0,
        "shafts.ring.inertia": 0.02,
        "shafts.carrier.inertia": 0.05, "shafts.carrier.initial_speed": 20.0,
        "shafts.wheel.inertia": 1.5, "shafts.wheel.quadratic_drag": 0.02,
        "shafts.wheel.damping": 0.05, "shafts.wheel.initial_speed": 20.0,
        "planetaries.p1.sun": "sun", "planetaries.p1.ring": "ring",
        "planetaries.p1.carrier": "carrier", "planetaries.p1.ratio": RATIO,
        "clutches.b_low.base": "ring", "clutches.b_low.follower": "ground",
        "clutches.b_low.initial.locked": True,
        "clutches.c_high.base": "sun", "clutches.c_high.follower": "ring",
        "friction.viscous_drag_coefficient": 0.05,
        "springs.halfshaft.base": "carrier", "springs.halfshaft.follower": "wheel",
        "springs.halfshaft.stiffness": 8000.0, "springs.halfshaft.damping": 5.0,
        "springs.halfshaft.initial_twist": 0.0, **changes}


def stored_and_lost_j(plant, sample) -> float:
    """Kinetic and spring energy, every clutch's heat and every dissipated energy."""
    stiffness = [spring.stiffness_nm_rad for spring in plant.params.driveline.springs]
    return (kinetic_energy_j(plant, sample)
            + sum(0.5 * k * s.twist_rad ** 2 for k, s in zip(stiffness, sample.springs,
                                                              strict=True))
            + sum(c.heat_j for c in sample.clutches) + sum(sample.clutch_drag_dissipated_j)
            + sum(s.dissipated_j for s in sample.shafts)
            + sum(s.dissipated_j for s in sample.springs))


def test_the_energy_balance_closes_through_locks_and_releases():
    """First gear on the brake, the handover to c_high (which slips, then locks), the brake
    applied again on the turning ring (slips, stops it, locks) under a reversed sun torque,
    then a coast with everything open: at every step the work of the applied torques
    (constant within a phase: sum of torque x the shaft's angle turned in it) equals the
    change of the kinetic and spring energy plus every clutch's heat, its viscous drag's
    work, the shafts' and the spring's dissipated energy, to 1e-9 relative."""
    plant = make_plant(validate(issue_transmission()))
    start = plant.sample()
    start_j = stored_and_lost_j(plant, start)
    brake_n, clutch_n = force_for_static_limit(300.0), force_for_static_limit(150.0)
    phases = [{"b_low/normal_force": brake_n, "sun/torque": 50.0, "wheel/torque": -5.0},
              {"c_high/normal_force": clutch_n, "sun/torque": 50.0, "wheel/torque": -5.0},
              {"b_low/normal_force": brake_n, "sun/torque": -20.0, "wheel/torque": -5.0},
              {}]
    work_j, angles, locks = 0.0, [s.angle_rad for s in start.shafts], []
    for commands in phases:
        torques = [commands.get(f"{name}/torque", 0.0) for name in plant.shaft_names]
        for sample in run(plant, 3000, commands):
            phase_work_j = sum(t * (s.angle_rad - a) for t, s, a in zip(
                torques, sample.shafts, angles, strict=True))
            assert start_j + work_j + phase_work_j == pytest.approx(
                stored_and_lost_j(plant, sample), rel=1e-9)
            locks.append(tuple(c.locked for c in sample.clutches))
        work_j += phase_work_j
        angles = [s.angle_rad for s in sample.shafts]
    changes = sum(a != b for a, b in zip(locks, locks[1:], strict=False))
    assert changes >= 4  # b_low releases, c_high locks and releases, b_low locks again
    assert {lock[0] for lock in locks} == {lock[1] for lock in locks} == {True, False}
    assert all(c.heat_j > 0.0 for c in sample.clutches)
    assert all(d > 0.0 for d in sample.clutch_drag_dissipated_j)


# -- the general solver against the rigid groups ------------------------------------------

CHAIN_PHASES = [  # a -c1-> b -c2-> c, torque on a and c: locks, a breakaway, releases
    {"c1/normal_force": 1500.0, "a/torque": 30.0, "c/torque": -10.0},
    {"c1/normal_force": 1500.0, "c2/normal_force": 800.0, "a/torque": 30.0, "c/torque": -10.0},
    {"c1/normal_force": 1500.0, "c2/normal_force": force_for_static_limit(5.0),
     "a/torque": 30.0, "c/torque": -60.0},
    {"c2/normal_force": 2000.0, "a/torque": -20.0, "c/torque": -10.0},
    {"c1/normal_force": 3000.0, "c2/normal_force": 3000.0, "a/torque": 10.0}]
DCT_PHASES = [  # c1 carries, hands over to c2 (an upshift), and back
    {"c1/normal_force": 3000.0, "engine/torque": 40.0, "output/torque": -20.0},
    {"c1/normal_force": 600.0, "c2/normal_force": 2500.0, "engine/torque": 40.0,
     "output/torque": -20.0},
    {"c2/normal_force": 3000.0, "engine/torque": 40.0, "output/torque": -20.0},
    {"c1/normal_force": 3000.0, "engine/torque": 60.0, "output/torque": -20.0}]


@pytest.mark.parametrize(("values", "phases"), [
    (chain(**{"shafts.a.initial_speed": 200.0, "shafts.b.initial_speed": 50.0}),
     CHAIN_PHASES),
    (dct(), DCT_PHASES)], ids=["chain", "dct"])
def test_the_general_solver_steps_a_gear_and_clutch_driveline_as_the_rigid_groups(values,
                                                                                phases):
    """A driveline of shafts, clutches and gears only (no damping: see below), stepped by
    TransmissionPlant (the general constraint basis) and by DrivelinePlant (rigid groups)
    under the same phases of constant inputs: every shaft speed agrees within 1e-9 of the
    speed range at every step, and every clutch locks and unlocks at the same step. (With
    shaft damping the rigid-groups solver interpolates a split step's speeds to first order
    where the general one solves the part again, a difference of order h^2 b / J.)"""
    params = validate(values)
    plants = [TransmissionPlant(params), DrivelinePlant(params)]
    speeds, locks = ([], []), ([], [])
    for commands in phases:
        for plant, plant_speeds, plant_locks in zip(plants, speeds, locks, strict=True):
            for sample in run(plant, 2000, commands):
                plant_speeds.append([s.speed_rad_s for s in sample.shafts])
                plant_locks.append([c.locked for c in sample.clutches])
    assert locks[0] == locks[1]
    transitions = sum(a != b for a, b in zip(locks[1], locks[1][1:], strict=False))
    assert transitions >= 3
    every_speed = [w for row in speeds[1] for w in row]
    tolerance = 1e-9 * (max(every_speed) - min(every_speed))
    for n, (general, rigid) in enumerate(zip(*speeds, strict=True)):
        assert general == pytest.approx(rigid, abs=tolerance), n


# -- order independence --------------------------------------------------------------------

def two_planetaries(reverse: bool) -> dict:
    """Two planetaries in series (p1's carrier drives p2's sun), a brake on each ring, a
    one-way brake on ring1, a clutch locking p1, a final gear and two halfshaft springs to
    two wheels; every list in the order given or reversed."""
    def listed(*names):
        return list(reversed(names)) if reverse else list(names)

    inertia = {"sun": 0.3, "ring1": 0.02, "carrier1": 0.05, "ring2": 0.03, "carrier2": 0.06,
               "axle": 0.1, "left": 1.0, "right": 1.2}
    return {
        "driveline.shafts": listed(*inertia),
        "driveline.clutches": listed("b1", "f1", "b2", "c_direct"),
        "driveline.gears": listed("final"), "driveline.planetaries": listed("p1", "p2"),
        "driveline.springs": listed("half_left", "half_right"),
        **{f"shafts.{name}.inertia": j for name, j in inertia.items()},
        "shafts.sun.damping": 0.01, "shafts.left.quadratic_drag": 0.01,
        "shafts.right.quadratic_drag": 0.012,
        "planetaries.p1.sun": "sun", "planetaries.p1.ring": "ring1",
        "planetaries.p1.carrier": "carrier1", "planetaries.p1.ratio": 1.5,
        "planetaries.p2.sun": "carrier1", "planetaries.p2.ring": "ring2",
        "planetaries.p2.carrier": "carrier2", "planetaries.p2.ratio": 2.0,
        "clutches.b1.base": "ring1", "clutches.b1.follower": "ground",
        "clutches.f1.base": "ground", "clutches.f1.follower": "ring1",
        "clutches.f1.one_way": True,
        "clutches.b2.base": "ground", "clutches.b2.follower": "ring2",
        "clutches.c_direct.base": "sun", "clutches.c_direct.follower": "ring1",
        "friction.viscous_drag_coefficient": 0.02,
        "gears.final.base": "carrier2", "gears.final.follower": "axle", "gears.final.ratio": 3.0,
        "springs.half_left.base": "axle", "springs.half_left.follower": "left",
        "springs.half_left.stiffness": 3000.0, "springs.half_left.damping": 2.0,
        "springs.half_right.base": "axle", "springs.half_right.follower": "right",
        "springs.half_right.stiffness": 3500.0, "springs.half_right.damping": 2.5,
        "springs.half_right.initial_twist": 0.001}


def test_a_transmission_gives_the_same_outputs_whatever_order_it_is_listed_in():
    """The two-planetary transmission listed forward and reversed (shafts, clutches, gears,
    planetaries, springs), given the same commands by name through a launch on b2 (f1
    holding ring1), a shift to c_direct (f1 overrunning) and a release: every output by
    name is equal bit for bit after every phase."""
    plants = [make_plant(validate(two_planetaries(reverse))) for reverse in (False, True)]
    phases = [{"b2/normal_force": 4000.0, "sun/torque": 30.0},
              {"b2/normal_force": 4000.0, "c_direct/normal_force": 3000.0, "sun/torque": 30.0},
              {"b1/normal_force": 2000.0, "sun/torque": -10.0, "left/torque": -5.0}]
    locked_seen = set()
    for commands in phases:
        named = []
        for plant in plants:
            run(plant, 3000, commands)
            named.append(dict(plant.sample().named_values(
                plant.shaft_names, plant.clutch_names, plant.spring_names)))
        assert named[0] == named[1]
        locked_seen |= {key for key, value in named[0].items()
                        if key.endswith(".locked") and value}
    assert {"b2.locked", "f1.locked", "c_direct.locked"} <= locked_seen
