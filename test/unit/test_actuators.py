"""The actuator models against closed forms derived by hand: the dead time, the hydraulic
valve, fill, contact and release, the servo's lag and speed limit, its spring curve, wear
from heat, the friction threshold, and the actuator.* parameter rules."""

import math
from typing import NamedTuple

import numpy as np
import pytest

from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.model.actuator import FILLING, IN_CONTACT, RETRACTED, ActuatorSample
from clutch_sim.model.dead_time import DeadTime
from clutch_sim.model.plant import ClutchPlant, Inputs, Sample

# Hydraulic defaults of the schema.
AREA_M2 = 1.0e-3  # piston area A
PRELOAD_N = 100.0  # return spring preload F0
SPRING_N_M = 2.0e4  # return spring rate k
KISS_STROKE_M = 1.5e-3  # stroke to kiss of a new clutch
REST_PA = PRELOAD_N / AREA_M2  # 1 bar: above it the piston leaves its rest
VALVE_TAU_S = 0.02
CONTACT_TAU_S = 0.005
DEAD_TIME_S = 0.005
WARM_K, COLD_K = 333.15, 253.15  # the ends of oil_temperature_vector
WARM_G, COLD_G = 5.0e-11, 1.33e-11  # conductance_vector there, m^3/(s Pa)
EIGHT_BAR_PA = 8.0e5
# The lags negligible: what the closed forms of the stroke and the contact leave out.
FAST_VALVE = {"actuator.dead_time": 0.0, "actuator.hydraulic.valve_time_constant": 1e-5,
              "actuator.hydraulic.pressure_build_up_time_constant": 1e-5}

# Electromechanical defaults of the schema.
SERVO_TAU_S = 0.01
MAX_SPEED_M_S = 0.1
TRAVELS_M = (0.002, 0.003, 0.004, 0.005, 0.006)
FORCES_N = (0.0, 400.0, 1100.0, 2000.0, 3000.0)
# A servo that reaches its command within a few steps (residual e^-10 per step).
FAST_SERVO = {"actuator.dead_time": 0.0, "actuator.electromechanical.servo_time_constant": 1e-5,
              "actuator.electromechanical.max_speed": 100.0}


class Step(NamedTuple):
    """The plant at the end of one step."""

    time_s: float
    actuator: ActuatorSample
    clutch: Sample
    valve_pa: float  # the hydraulic valve's pressure (0 for a servo)


def plant_with(model: str, values: dict | None = None) -> ClutchPlant:
    return ClutchPlant(validate({"actuator.model": model, **(values or {})}))


def run(plant: ClutchPlant, command: float, duration_s: float, **inputs) -> list[Step]:
    """Hold `command` (Pa or m) from now for `duration_s`; the plant after every step."""
    plant.set_inputs(Inputs(actuator_command=command, **inputs))
    steps = []
    for _ in range(round(duration_s / plant.dt_s)):
        plant.advance(1)
        steps.append(Step(plant.time_s, plant.actuator.sample(), plant.sample(),
                          getattr(plant.actuator, "valve_pressure_pa", 0.0)))
    return steps


def released(model: str, engage: float, release: float, engage_s: float,
             release_s: float) -> list[Step]:
    """The steps after `release` follows `engage` (in contact by then) on a new plant."""
    plant = plant_with(model)
    run(plant, engage, engage_s)
    assert plant.actuator.force_n > 0.0
    return run(plant, release, release_s)


def first(steps: list[Step], predicate) -> Step:
    return next(s for s in steps if predicate(s))


def in_contact(step: Step) -> bool:
    return step.actuator.phase == IN_CONTACT


def solve(f, low: float, high: float) -> float:
    """The root of f in [low, high] (f changes sign there), by bisection."""
    below = f(low) < 0.0
    for _ in range(200):
        middle = 0.5 * (low + high)
        if (f(middle) < 0.0) == below:
            low = middle
        else:
            high = middle
    return 0.5 * (low + high)


# --- Hydraulic closed forms ---------------------------------------------------------------

def stroke_tau_s(conductance: float) -> float:
    """The stroke's lag: A dx/dt = G (p_v - (F0 + k x) / A) gives (A^2 / (G k)) dx/dt =
    (p_v A - F0) / k - x."""
    return AREA_M2 ** 2 / (conductance * SPRING_N_M)


def kiss_pressure_pa(wear_m: float = 0.0) -> float:
    """The spring's pressure at the kiss point: p_kiss = (F0 + k (x_kiss + wear)) / A."""
    return (PRELOAD_N + SPRING_N_M * (KISS_STROKE_M + wear_m)) / AREA_M2


def stroke_end_m(pressure_pa: float) -> float:
    """Where a held valve pressure would stroke the piston: x_inf = (p A - F0) / k."""
    return (pressure_pa * AREA_M2 - PRELOAD_N) / SPRING_N_M


def stroke_m(pressure_pa: float, conductance: float, t_s: float) -> float:
    """The stroke t after a step to p from rest, lags negligible: x_inf (1 - e^(-t/tau_s))."""
    return stroke_end_m(pressure_pa) * -math.expm1(-t_s / stroke_tau_s(conductance))


def fill_time_s(pressure_pa: float, conductance: float, wear_m: float = 0.0) -> float:
    """When that stroke reaches x_kiss + wear: t_fill = -tau_s ln(1 - (x_kiss + wear) /
    x_inf); infinite when x_inf does not pass the kiss point."""
    share = (KISS_STROKE_M + wear_m) / stroke_end_m(pressure_pa)
    return -stroke_tau_s(conductance) * math.log1p(-share) if share < 1.0 else math.inf


def chamber_pa(t_s: float, target_pa: float, valve0_pa: float, chamber0_pa: float,
               valve_tau_s: float, chamber_tau_s: float) -> float:
    """Two lags in series under a held command: tau_v dp_v/dt = u - p_v, tau dp_c/dt = p_v -
    p_c. With e_v = p_v - u = E e^(-t/tau_v), E = p_v0 - u, the particular solution is
    e_c = E tau_v / (tau_v - tau) e^(-t/tau_v) (and E t/tau e^(-t/tau) for tau_v = tau); the
    free one, C e^(-t/tau), makes e_c(0) = p_c0 - u."""
    valve_error, chamber_error = valve0_pa - target_pa, chamber0_pa - target_pa
    decay = math.exp(-t_s / chamber_tau_s)
    if valve_tau_s == chamber_tau_s:
        return target_pa + (chamber_error + valve_error * t_s / chamber_tau_s) * decay
    gain = valve_error * valve_tau_s / (valve_tau_s - chamber_tau_s)
    return target_pa + gain * math.exp(-t_s / valve_tau_s) + (chamber_error - gain) * decay


class Fill(NamedTuple):
    """A step to p from rest (p_v = p_c = 0) with the lags: the valve reaches F0 / A at
    start_s (its own step response after the dead time); from there p_c is the spring's
    pressure behind both lags and reaches p_kiss at kiss_s."""

    start_s: float
    kiss_s: float
    stroke_tau_s: float

    def stroke_m(self, pressure_pa: float, valve_tau_s: float, t_s: float) -> float:
        if t_s <= self.start_s:
            return 0.0
        p_c = chamber_pa(t_s - self.start_s, pressure_pa, REST_PA, REST_PA, valve_tau_s,
                         self.stroke_tau_s)
        return (p_c * AREA_M2 - PRELOAD_N) / SPRING_N_M


def fill_with_lags(pressure_pa: float, conductance: float, dead_time_s: float,
                   valve_tau_s: float, wear_m: float = 0.0) -> Fill:
    start_s = dead_time_s - valve_tau_s * math.log1p(-REST_PA / pressure_pa)
    tau_s = stroke_tau_s(conductance)
    p_kiss = kiss_pressure_pa(wear_m)
    kiss_s = start_s + solve(lambda t: chamber_pa(t, pressure_pa, REST_PA, REST_PA, valve_tau_s,
                                                  tau_s) - p_kiss, 0.0, 100.0 * tau_s)
    return Fill(start_s, kiss_s, tau_s)


# --- Electromechanical closed form --------------------------------------------------------

def spring_force_n(position_m: float, wear_m: float = 0.0) -> float:
    """F_n = force(x - wear): linear between the points, 0 below the first (force_vector[0]
    is 0), held beyond the last."""
    return float(np.interp(position_m - wear_m, TRAVELS_M, FORCES_N, left=0.0))


def test_the_constants_here_are_the_schema_defaults():
    params = validate({})
    for name, value in (("piston_area", AREA_M2), ("return_spring_preload", PRELOAD_N),
                        ("return_spring_rate", SPRING_N_M), ("stroke_to_kiss", KISS_STROKE_M),
                        ("valve_time_constant", VALVE_TAU_S),
                        ("pressure_build_up_time_constant", CONTACT_TAU_S),
                        ("oil_temperature", WARM_K),
                        ("oil_temperature_vector", (COLD_K, 278.15, 298.15, WARM_K)),
                        ("conductance_vector", (COLD_G, 2.2e-11, 3.6e-11, WARM_G))):
        assert params["actuator.hydraulic." + name] == value
    for name, value in (("servo_time_constant", SERVO_TAU_S), ("max_speed", MAX_SPEED_M_S),
                        ("travel_vector", TRAVELS_M), ("force_vector", FORCES_N)):
        assert params["actuator.electromechanical." + name] == value
    assert params["actuator.dead_time"] == DEAD_TIME_S
    assert params["actuator.model"] == "ideal" and params["friction.threshold_force"] == 1.0
    assert params["sim.step_rate"] == 10000.0


# --- Dead time ----------------------------------------------------------------------------

def outputs(delay: DeadTime, steps: int) -> list[float]:
    return [delay.advance() for _ in range(steps)]


def test_dead_time_delays_by_whole_steps_from_a_zero_history():
    delay = DeadTime(3)
    assert delay.output == 0.0
    delay.give(2.0)
    assert outputs(delay, 5) == [0.0, 0.0, 0.0, 2.0, 2.0]
    delay.give(-1.0)  # the unit itself passes any value: the actuators clamp at 0
    assert outputs(delay, 4) == [2.0, 2.0, 2.0, -1.0]
    instant = DeadTime(0)
    instant.give(5.0)
    assert outputs(instant, 2) == [5.0, 5.0]


def test_dead_time_keeps_every_change_and_the_last_of_a_step():
    delay = DeadTime(2)
    delay.give(1.0)
    delay.give(3.0)  # within the same step: only the last reaches the output
    assert outputs(delay, 1) == [0.0]
    delay.give(3.0)  # unchanged: does not restart the delay
    delay.give(4.0)
    assert outputs(delay, 4) == [0.0, 3.0, 4.0, 4.0]


def test_a_shorter_dead_time_applies_to_the_commands_still_on_their_way():
    delay = DeadTime(10)
    delay.give(1.0)  # at step 0: due at 10, then at 3 with the new delay
    outputs(delay, 2)
    delay.delay_steps = 3
    delay.give(2.0)  # at step 2: due at 5
    assert outputs(delay, 10) == [0.0] + [1.0] * 2 + [2.0] * 7


# --- Hydraulic: valve ---------------------------------------------------------------------

@pytest.mark.parametrize("dead_time_s, delay_steps", [
    (0.0, 0), (0.005, 50), (0.00523, 52), (0.00527, 53)])  # rounded to whole 0.1 ms steps
def test_valve_step_response_starts_after_the_dead_time(dead_time_s, delay_steps):
    # tau_v dp_v/dt = p (t >= d) - p_v, p_v(0) = 0: p_v = p (1 - e^(-(t - d)/tau_v)) after d.
    # Below F0 / A the piston rests and the chamber has the valve's pressure.
    pressure_pa = 0.8 * REST_PA
    plant = plant_with("hydraulic", {"actuator.dead_time": dead_time_s})
    delay_s = delay_steps * plant.dt_s
    for step in run(plant, pressure_pa, 0.1):
        after_s = step.time_s - delay_s
        expected = pressure_pa * -math.expm1(-after_s / VALVE_TAU_S) if after_s > 0 else 0.0
        assert step.valve_pa == pytest.approx(expected, rel=1e-12, abs=1e-9)
        assert step.actuator.pressure_pa == step.valve_pa
        assert step.actuator.position_m == 0.0 and step.actuator.phase == RETRACTED
        assert step.clutch.normal_force_n == 0.0


def test_the_valve_follows_a_command_change_one_dead_time_later():
    # Superposition of two delayed steps: p1 at 0, then p2 - p1 at t2 (both reach it d later).
    p1_pa, p2_pa, t2_s = 6.0e5, 2.0e5, 0.02
    plant = plant_with("hydraulic")
    steps = run(plant, p1_pa, t2_s) + run(plant, p2_pa, 0.08)
    for step in steps:
        valve = 0.0
        for start_s, size_pa in ((DEAD_TIME_S, p1_pa), (t2_s + DEAD_TIME_S, p2_pa - p1_pa)):
            if step.time_s > start_s:
                valve += size_pa * -math.expm1(-(step.time_s - start_s) / VALVE_TAU_S)
        assert step.valve_pa == pytest.approx(valve, rel=1e-11, abs=1e-6)


def test_a_negative_pressure_command_reads_as_zero():
    resting = plant_with("hydraulic")
    for step in run(resting, -5.0e5, 0.05):
        assert (step.valve_pa, step.actuator.pressure_pa, step.actuator.position_m) == (
            0.0, 0.0, 0.0)
    # In contact, releasing to -8 bar is releasing to 0.
    negative = released("hydraulic", EIGHT_BAR_PA, -EIGHT_BAR_PA, 0.15, 0.4)
    assert negative == released("hydraulic", EIGHT_BAR_PA, 0.0, 0.15, 0.4)
    assert negative[-1].actuator.phase == RETRACTED


# --- Hydraulic: fill ----------------------------------------------------------------------

def test_the_issue_fill_times_follow_from_the_schema_defaults():
    # An 8 bar pulse at the ends of the oil temperature table, by the closed form.
    assert fill_time_s(EIGHT_BAR_PA, WARM_G) == pytest.approx(0.044, abs=1e-3)
    assert fill_time_s(EIGHT_BAR_PA, COLD_G) == pytest.approx(0.165, abs=1e-3)
    # ... and with the default dead time and valve lag in front of the stroke.
    for conductance, about_s in ((WARM_G, 0.070), (COLD_G, 0.190)):
        fill = fill_with_lags(EIGHT_BAR_PA, conductance, DEAD_TIME_S, VALVE_TAU_S)
        assert fill.kiss_s == pytest.approx(about_s, abs=3e-3)


@pytest.mark.parametrize("oil_k, conductance", [(WARM_K, WARM_G), (COLD_K, COLD_G)])
@pytest.mark.parametrize("wear_m", [0.0, 5e-4])
def test_fill_time_and_stroke_with_negligible_lags(oil_k, conductance, wear_m):
    plant = plant_with("hydraulic", {**FAST_VALVE, "actuator.hydraulic.oil_temperature": oil_k,
                                     "actuator.initial_wear": wear_m})
    t_fill = fill_time_s(EIGHT_BAR_PA, conductance, wear_m)
    steps = run(plant, EIGHT_BAR_PA, t_fill + 0.01)
    contact = first(steps, in_contact)
    # The lags left out only delay the fill (by about tau_v = 10 us).
    assert 0.0 <= contact.time_s - t_fill < 2 * plant.dt_s
    assert contact.actuator.position_m == KISS_STROKE_M + wear_m
    for step in steps[:steps.index(contact)]:
        assert step.actuator.phase == FILLING
        assert step.clutch.normal_force_n == 0.0
        # The stroke lags the closed form by about 10 us: x_inf / tau_s * 10 us <= 0.4 um.
        expected_m = stroke_m(EIGHT_BAR_PA, conductance, step.time_s)
        assert step.actuator.position_m == pytest.approx(expected_m, abs=1e-6)
        assert step.actuator.position_m < KISS_STROKE_M + wear_m


@pytest.mark.parametrize("oil_k, conductance", [
    (WARM_K, WARM_G), (COLD_K, COLD_G),
    (200.0, COLD_G), (400.0, WARM_G),  # held at the ends
    (265.65, 0.5 * (1.33e-11 + 2.2e-11)), (288.15, 0.5 * (2.2e-11 + 3.6e-11)),
    (315.65, 0.5 * (3.6e-11 + 5.0e-11)),  # midway between breakpoints
])
def test_the_stroke_speed_follows_the_conductance_of_the_oil_temperature(oil_k, conductance):
    plant = plant_with("hydraulic", {**FAST_VALVE, "actuator.hydraulic.oil_temperature": oil_k})
    assert plant.actuator.stroke_time_constant_s == pytest.approx(stroke_tau_s(conductance),
                                                                  rel=1e-12)
    step = run(plant, EIGHT_BAR_PA, 0.02)[-1]
    assert step.actuator.position_m == pytest.approx(
        stroke_m(EIGHT_BAR_PA, conductance, step.time_s), abs=1e-6)


@pytest.mark.parametrize("oil_k, conductance", [(WARM_K, WARM_G), (COLD_K, COLD_G)])
def test_fill_with_the_default_dead_time_and_valve_lag(oil_k, conductance):
    plant = plant_with("hydraulic", {"actuator.hydraulic.oil_temperature": oil_k})
    fill = fill_with_lags(EIGHT_BAR_PA, conductance, DEAD_TIME_S, VALVE_TAU_S)
    steps = run(plant, EIGHT_BAR_PA, fill.kiss_s + 0.005)
    contact = first(steps, in_contact)
    assert 0.0 < contact.time_s - fill.kiss_s <= plant.dt_s  # the end of fill is exact
    for step in steps[:steps.index(contact)]:
        expected_m = fill.stroke_m(EIGHT_BAR_PA, VALVE_TAU_S, step.time_s)
        assert step.actuator.position_m == pytest.approx(expected_m, rel=1e-9, abs=1e-13)
        before_m = fill.stroke_m(EIGHT_BAR_PA, VALVE_TAU_S, step.time_s - plant.dt_s)
        assert step.actuator.speed_m_s == pytest.approx((expected_m - before_m) / plant.dt_s,
                                                        rel=1e-6, abs=1e-8)
        assert step.actuator.phase == (FILLING if step.time_s > fill.start_s else RETRACTED)


@pytest.mark.parametrize("pressure_pa, wear_m", [
    (kiss_pressure_pa(), 0.0),  # x_inf is the kiss stroke itself
    (kiss_pressure_pa() - 1.0e4, 0.0),
    (kiss_pressure_pa() + 5.0e3, 5e-4),  # would fill a new clutch, not this worn one
])
def test_no_fill_when_the_stroke_end_does_not_pass_the_kiss_point(pressure_pa, wear_m):
    plant = plant_with("hydraulic", {**FAST_VALVE, "sim.step_rate": 1000.0,
                                     "actuator.initial_wear": wear_m})
    assert fill_time_s(pressure_pa, WARM_G, wear_m) == math.inf
    steps = run(plant, pressure_pa, 15 * stroke_tau_s(WARM_G))
    for step in steps:
        assert step.actuator.phase != IN_CONTACT and step.clutch.normal_force_n == 0.0
        assert step.actuator.position_m <= KISS_STROKE_M + wear_m
    assert steps[-1].actuator.position_m == pytest.approx(stroke_end_m(pressure_pa), rel=1e-6)


# --- Hydraulic: contact -------------------------------------------------------------------

@pytest.mark.parametrize("pressure_pa", [EIGHT_BAR_PA, 2.0e6])
@pytest.mark.parametrize("wear_m", [0.0, 5e-4])
def test_contact_force_builds_up_from_the_end_of_fill(pressure_pa, wear_m):
    # From the end of fill (t_c, p_c = p_kiss) with the valve settled at p:
    # tau_c dp_c/dt = p - p_c, so F_n = A (p - p_kiss) (1 - e^(-(t - t_c)/tau_c)).
    valve_tau_s = 1e-5
    plant = plant_with("hydraulic", {"actuator.dead_time": 0.0, "actuator.initial_wear": wear_m,
                                     "actuator.hydraulic.valve_time_constant": valve_tau_s})
    fill = fill_with_lags(pressure_pa, WARM_G, 0.0, valve_tau_s, wear_m)
    steps = run(plant, pressure_pa, fill.kiss_s + 0.2)  # 40 tau_c: settled at the end
    full_n = AREA_M2 * (pressure_pa - kiss_pressure_pa(wear_m))
    for step in steps:
        after_s = step.time_s - fill.kiss_s
        expected_n = full_n * -math.expm1(-after_s / CONTACT_TAU_S) if after_s > 0 else 0.0
        assert step.clutch.normal_force_n == pytest.approx(
            expected_n if expected_n > 1.0 else 0.0, rel=1e-9, abs=1e-6)  # threshold 1 N
        if after_s > 0:
            assert step.actuator.position_m == step.actuator.kiss_point_m == KISS_STROKE_M + wear_m
            assert step.actuator.pressure_pa == pytest.approx(
                kiss_pressure_pa(wear_m) + expected_n / AREA_M2, rel=1e-11)
    assert steps[-1].clutch.normal_force_n == pytest.approx(full_n, rel=1e-12)


def settled_contact(values: dict, pressure_pa: float) -> ClutchPlant:
    """A plant whose valve and chamber have both settled at `pressure_pa` in contact."""
    plant = plant_with("hydraulic", values)
    run(plant, pressure_pa, 1.0)  # at least 50 time constants
    assert plant.actuator.valve_pressure_pa == pytest.approx(pressure_pa, rel=1e-13)
    assert plant.actuator.pressure_pa == pytest.approx(pressure_pa, rel=1e-13)
    return plant


@pytest.mark.parametrize("valve_tau_s, contact_tau_s", [
    (VALVE_TAU_S, CONTACT_TAU_S), (0.01, 0.01), (0.0101, 0.01), (1e-5, CONTACT_TAU_S),
    (0.005, 1e-4)])
@pytest.mark.parametrize("new_pa", [EIGHT_BAR_PA, 3.0e5])
def test_contact_pressure_follows_both_lags_after_a_command_change(valve_tau_s, contact_tau_s,
                                                                   new_pa):
    # Settled at p1: after the dead time both lags in series start from p_v = p_c = p1.
    old_pa = 5.0e5
    values = {"actuator.hydraulic.valve_time_constant": valve_tau_s,
              "actuator.hydraulic.pressure_build_up_time_constant": contact_tau_s}
    plant = settled_contact(values, old_pa)
    start_s = plant.time_s + DEAD_TIME_S
    for step in run(plant, new_pa, 0.1):
        after_s = step.time_s - start_s
        p_c = chamber_pa(max(after_s, 0.0), new_pa, old_pa, old_pa, valve_tau_s,
                         contact_tau_s)
        expected_n = AREA_M2 * (p_c - kiss_pressure_pa())
        assert step.actuator.pressure_pa == pytest.approx(p_c, rel=1e-11)
        assert step.clutch.normal_force_n == pytest.approx(expected_n, rel=1e-9, abs=1e-6)
        assert step.actuator.phase == IN_CONTACT


def test_release_returns_to_the_kiss_pressure_strokes_back_and_rests():
    # Released from a settled 8 bar contact to 0 (no dead time):
    #   contact: p_c(t) by both lags in series from p_v = p_c = p, until p_c = p_kiss at t1
    #   stroke:  the valve is at 0 by then (e^(-t1/tau_v) underflows): p_c = p_kiss
    #            e^(-(t - t1)/tau_s), x = (A p_c - F0) / k, until p_c = F0 / A at t2 = t1 +
    #            tau_s ln(p_kiss A / F0)
    #   rest:    x = 0, F_n = 0, p_c = p_v
    valve_tau_s = 1e-5
    plant = settled_contact({"actuator.dead_time": 0.0,
                             "actuator.hydraulic.valve_time_constant": valve_tau_s},
                            EIGHT_BAR_PA)
    start_s, p_kiss, tau_s = plant.time_s, kiss_pressure_pa(), stroke_tau_s(WARM_G)

    def contact_pa(t_s):
        return chamber_pa(t_s, 0.0, EIGHT_BAR_PA, EIGHT_BAR_PA, valve_tau_s, CONTACT_TAU_S)

    t1 = solve(lambda t: contact_pa(t) - p_kiss, 0.0, 1.0)
    t2 = t1 + tau_s * math.log(p_kiss / REST_PA)
    steps = run(plant, 0.0, t2 + 0.05)
    for step in steps:
        t = step.time_s - start_s
        sample = step.actuator
        if t < t1:
            assert sample.phase == IN_CONTACT and sample.position_m == KISS_STROKE_M
            assert step.clutch.normal_force_n == pytest.approx(
                AREA_M2 * (contact_pa(t) - p_kiss), rel=1e-9, abs=1e-6)
        elif t1 + plant.dt_s < t < t2:
            assert step.clutch.normal_force_n == 0.0 and sample.phase == FILLING
            p_c = p_kiss * math.exp(-(t - t1) / tau_s)
            assert sample.pressure_pa == pytest.approx(p_c, rel=1e-9)
            assert sample.position_m == pytest.approx(
                (AREA_M2 * p_c - PRELOAD_N) / SPRING_N_M, rel=1e-9, abs=1e-13)
            assert sample.speed_m_s < 0.0
        elif t >= t2 + plant.dt_s:
            assert sample.phase == RETRACTED and step.clutch.normal_force_n == 0.0
            assert sample.position_m == 0.0 and sample.pressure_pa == step.valve_pa
    assert steps[-1].actuator.pressure_pa == 0.0 and steps[-1].actuator.speed_m_s == 0.0


@pytest.mark.parametrize("valve_tau_s", [VALVE_TAU_S, 1e-5])
def test_a_kiss_point_at_rest_is_met_when_the_valve_passes_the_preload_pressure(valve_tau_s):
    # stroke_to_kiss 0: p_kiss = F0 / A, so the contact starts where the valve's step response
    # passes F0 / A, at t0 = -tau_v ln(1 - F0 / (A p)) (2.67 ms for tau_v = 20 ms); from
    # there p_c follows both lags from p_v = p_c = F0 / A and F_n = A (p_c - F0 / A).
    plant = plant_with("hydraulic", {"actuator.dead_time": 0.0,
                                     "actuator.hydraulic.valve_time_constant": valve_tau_s,
                                     "actuator.hydraulic.stroke_to_kiss": 0.0,
                                     "friction.threshold_force": 0.0})  # every newton shows
    assert plant.actuator.kiss_pressure_pa == REST_PA
    t0 = -valve_tau_s * math.log1p(-REST_PA / EIGHT_BAR_PA)
    for step in run(plant, EIGHT_BAR_PA, 0.02):
        assert step.actuator.position_m == 0.0
        if step.time_s > t0:
            p_c = chamber_pa(step.time_s - t0, EIGHT_BAR_PA, REST_PA, REST_PA, valve_tau_s,
                             CONTACT_TAU_S)
            assert step.actuator.pressure_pa == pytest.approx(p_c, rel=1e-9), step.time_s
            assert step.actuator.phase == IN_CONTACT
            assert step.clutch.normal_force_n == pytest.approx(AREA_M2 * (p_c - REST_PA),
                                                               rel=1e-9)
        else:
            assert step.actuator.pressure_pa == step.valve_pa < REST_PA


@pytest.mark.parametrize("step_rate_hz", [10000.0, 100000.0])
def test_the_hydraulic_result_does_not_depend_on_the_step(step_rate_hz):
    # Exact exponentials and located phase changes: a fill, contact and release at 1 kHz and
    # at step_rate_hz agree at every common instant (each 1 ms).
    def trace(rate_hz):
        plant = plant_with("hydraulic", {"sim.step_rate": rate_hz})
        per_ms = round(rate_hz / 1000.0)
        steps = run(plant, EIGHT_BAR_PA, 0.15) + run(plant, 0.0, 0.45)
        return steps[per_ms - 1::per_ms]

    coarse, fine = trace(1000.0), trace(step_rate_hz)
    assert len(coarse) == len(fine) == 600
    phases = {step.actuator.phase for step in coarse}
    assert phases == {RETRACTED, FILLING, IN_CONTACT}
    for a, b in zip(coarse, fine, strict=True):
        assert a.time_s == pytest.approx(b.time_s, rel=1e-12)
        assert a.valve_pa == pytest.approx(b.valve_pa, rel=1e-9, abs=1e-6)
        assert a.actuator.pressure_pa == pytest.approx(b.actuator.pressure_pa, rel=1e-9,
                                                       abs=1e-6)
        assert a.actuator.position_m == pytest.approx(b.actuator.position_m, rel=1e-9,
                                                      abs=1e-12)
        assert a.clutch.normal_force_n == pytest.approx(b.clutch.normal_force_n, rel=1e-9,
                                                        abs=1e-6)


# --- Electromechanical --------------------------------------------------------------------

@pytest.mark.parametrize("step_rate_hz", [1000.0, 10000.0, 100000.0])
def test_servo_first_order_lag_after_the_dead_time(step_rate_hz):
    # Below the speed limit each step takes (x_cmd - x)(1 - e^(-dt/tau_a)): at step ends
    # x = x_cmd (1 - e^(-(t - d)/tau_a)) exactly, whatever the step.
    command_m = 1e-4  # first move 1e-4 (1 - e^-0.1) < max_speed dt at every rate
    plant = plant_with("electromechanical", {"sim.step_rate": step_rate_hz})

    def travel_m(t_s):
        return command_m * -math.expm1(-(t_s - DEAD_TIME_S) / SERVO_TAU_S) if (
            t_s > DEAD_TIME_S) else 0.0

    for step in run(plant, command_m, 0.08):
        assert step.actuator.position_m == pytest.approx(travel_m(step.time_s), rel=1e-9,
                                                         abs=1e-15)
        assert step.actuator.speed_m_s == pytest.approx(
            (travel_m(step.time_s) - travel_m(step.time_s - plant.dt_s)) / plant.dt_s,
            rel=1e-6, abs=1e-12)
        assert step.clutch.normal_force_n == 0.0  # short of the kiss point
        assert step.actuator.pressure_pa == 0.0


@pytest.mark.parametrize("start_m, command_m", [(0.0, 0.005), (0.005, 0.0)])
def test_a_large_servo_step_is_a_speed_limited_ramp_then_the_lag(start_m, command_m):
    # The lag's move (x_cmd - x) lam, lam = 1 - e^(-dt/tau_a), exceeds v dt while
    # |x_cmd - x| > v dt / lam: steps 1..N move exactly v dt, N = floor(M) + 1 with
    # M = |x_cmd - x0| / (v dt) - 1 / lam; then x_cmd - x = (x_cmd - x_N) e^(-(n - N) dt/tau_a).
    plant = plant_with("electromechanical", {"actuator.dead_time": 0.0})
    if start_m:
        run(plant, start_m, 1.0)
        assert plant.actuator.position_m == pytest.approx(start_m, abs=1e-15)
    x0, dt, sign = plant.actuator.position_m, plant.dt_s, math.copysign(1.0, command_m - start_m)
    move_m = MAX_SPEED_M_S * dt
    lam = -math.expm1(-dt / SERVO_TAU_S)
    ramp_steps = math.floor(abs(command_m - x0) / move_m - 1.0 / lam) + 1
    steps = run(plant, command_m, 0.1)
    for n, step in enumerate(steps, start=1):
        if n <= ramp_steps:
            expected = x0 + sign * n * move_m
            assert step.actuator.speed_m_s == pytest.approx(sign * MAX_SPEED_M_S, rel=1e-9)
        else:
            ramp_end = x0 + sign * ramp_steps * move_m
            expected = command_m - (command_m - ramp_end) * math.exp(-(n - ramp_steps) * dt
                                                                     / SERVO_TAU_S)
            assert abs(step.actuator.speed_m_s) < MAX_SPEED_M_S
        assert step.actuator.position_m == pytest.approx(expected, rel=1e-9, abs=1e-13), n
    increments = np.diff([x0] + [s.actuator.position_m for s in steps[:ramp_steps]])
    assert np.allclose(increments, sign * move_m, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize("wear_m", [0.0, 5e-4])
@pytest.mark.parametrize("command_m", [0.001, 0.002, 0.0022, 0.0025, 0.0035, 0.0048, 0.006])
def test_the_spring_curve_at_and_beyond_the_kiss_point_moved_by_wear(wear_m, command_m):
    plant = plant_with("electromechanical", {**FAST_SERVO, "actuator.initial_wear": wear_m})
    step = run(plant, command_m, 0.002)[-1]
    sample = step.actuator
    assert sample.position_m == pytest.approx(command_m, rel=1e-12)
    assert sample.kiss_point_m == TRAVELS_M[0] + wear_m and sample.wear_m == wear_m
    # Hand values: between (x_i, F_i) and (x_i+1, F_i+1), F = F_i + (F_i+1 - F_i)(s - x_i) /
    # 1 mm with s = x - wear; nothing below the kiss point x_kiss + wear.
    travel_m = command_m - wear_m
    hand = {0.0005: 0.0, 0.001: 0.0, 0.0015: 0.0, 0.0017: 0.0, 0.002: 0.0, 0.0022: 80.0,
            0.0025: 200.0, 0.003: 400.0, 0.0035: 750.0, 0.0043: 1370.0, 0.0048: 1820.0,
            0.0055: 2500.0, 0.006: 3000.0}[round(travel_m, 7)]
    assert sample.phase == (IN_CONTACT if hand > 0 else FILLING)
    assert plant.actuator.force_n == pytest.approx(hand, rel=1e-9, abs=1e-9)
    assert step.clutch.normal_force_n == pytest.approx(hand if hand > 1.0 else 0.0, rel=1e-9,
                                                       abs=1e-9)


def test_travel_back_below_the_kiss_point_gives_no_force():
    plant = plant_with("electromechanical", {"actuator.dead_time": 0.0})
    run(plant, 0.004, 0.5)
    assert plant.actuator.force_n == pytest.approx(1100.0, rel=1e-9)
    steps = run(plant, 0.0, 0.2)
    for step in steps:
        x = step.actuator.position_m
        expected = spring_force_n(x)
        assert step.clutch.normal_force_n == pytest.approx(
            expected if expected > 1.0 else 0.0, rel=1e-9, abs=1e-9)
        if x <= TRAVELS_M[0]:
            assert step.clutch.normal_force_n == 0.0 and step.actuator.phase != IN_CONTACT
            assert not step.clutch.engaged
    assert steps[-1].actuator.position_m < 1e-9


def test_a_negative_travel_command_reads_as_zero():
    resting = plant_with("electromechanical")
    assert all(s.actuator.position_m == 0.0 for s in run(resting, -0.001, 0.05))
    negative = released("electromechanical", 0.004, -0.004, 0.1, 0.1)
    assert negative == released("electromechanical", 0.004, 0.0, 0.1, 0.1)
    assert min(step.actuator.position_m for step in negative) >= 0.0


# --- Friction threshold -------------------------------------------------------------------

@pytest.mark.parametrize("model, command, force_n", [
    ("electromechanical", 0.002125, 50.0),  # 400 N/mm x 0.125 mm
    ("electromechanical", 0.0025, 200.0),
    ("hydraulic", kiss_pressure_pa() + 5.0e4, 50.0),  # A (p - p_kiss), settled
    ("hydraulic", kiss_pressure_pa() + 2.0e5, 200.0),
])
def test_the_friction_threshold_applies_to_the_actuator_force(model, command, force_n):
    threshold_n = 100.0
    values = {**(FAST_SERVO if model == "electromechanical" else FAST_VALVE),
              "friction.threshold_force": threshold_n, "initial.base_speed": 10.0,
              "plant.base_inertia": 100.0, "plant.follower_inertia": 100.0}
    plant = plant_with(model, values)
    step = run(plant, command, 1.0 if model == "hydraulic" else 0.002)[-1]
    assert plant.actuator.force_n == pytest.approx(force_n, rel=1e-9)
    applied_n = force_n if force_n > threshold_n else 0.0
    assert step.clutch.normal_force_n == pytest.approx(applied_n, rel=1e-9)
    assert step.clutch.engaged == (applied_n > 0.0)
    assert (step.clutch.clutch_torque_nm != 0.0) == (applied_n > 0.0)


# --- Wear ---------------------------------------------------------------------------------

SLIPPING = {"initial.base_speed": 200.0, "plant.base_inertia": 10.0,
            "plant.follower_inertia": 10.0, "actuator.wear_per_joule": 1e-6,
            "actuator.initial_wear": 1e-4}


def check_wear(step: Step, initial_m: float, per_joule_m: float) -> float:
    """wear = initial_wear + wear_per_joule x heat, as the actuator reports it."""
    wear = initial_m + per_joule_m * step.clutch.heat_j
    assert step.actuator.wear_m == pytest.approx(wear, rel=1e-12, abs=1e-18)
    return wear


def test_servo_wear_from_heat_moves_the_kiss_point_and_the_force():
    params = validate({"actuator.model": "electromechanical", **FAST_SERVO, **SLIPPING})
    plant = ClutchPlant(params)
    command_m = 0.004
    steps = run(plant, command_m, 0.06)
    for step in steps:
        wear = check_wear(step, 1e-4, 1e-6)
        assert step.actuator.kiss_point_m == pytest.approx(TRAVELS_M[0] + wear, rel=1e-12)
        # Always the current kiss point's curve, at the travel reached.
        expected_n = spring_force_n(step.actuator.position_m, wear)
        assert step.clutch.normal_force_n == pytest.approx(expected_n, rel=1e-9, abs=1e-9)
    last = steps[-1]
    assert not last.clutch.locked and last.clutch.heat_j > 500.0  # the wear is substantial
    assert last.actuator.wear_m > 6e-4
    assert last.clutch.normal_force_n < spring_force_n(command_m, 6e-4) < 1100.0
    fresh = ClutchPlant(params)  # what ~/reset builds
    assert fresh.heat_j == 0.0
    assert fresh.actuator.sample().wear_m == 1e-4
    assert fresh.actuator.sample().kiss_point_m == TRAVELS_M[0] + 1e-4
    step = run(fresh, command_m, fresh.dt_s)[-1]  # no force yet in this step: no heat
    assert step.clutch.heat_j == 0.0 and step.actuator.wear_m == 1e-4
    assert step.clutch.normal_force_n == pytest.approx(
        spring_force_n(step.actuator.position_m, 1e-4), rel=1e-12)


def test_hydraulic_wear_from_heat_moves_the_kiss_pressure_and_the_force():
    # In contact with p_c settled at p: F_n = A (p - p_kiss) = A p - F0 - k (x_kiss + wear).
    params = validate({"actuator.model": "hydraulic", **FAST_VALVE, **SLIPPING})
    plant = ClutchPlant(params)
    steps = run(plant, EIGHT_BAR_PA, 0.15)
    contact = first(steps, in_contact)
    assert contact.time_s >= fill_time_s(EIGHT_BAR_PA, WARM_G, 1e-4)  # no heat before contact
    for step in steps:
        wear = check_wear(step, 1e-4, 1e-6)
        sample = step.actuator
        assert sample.kiss_point_m == pytest.approx(KISS_STROKE_M + wear, rel=1e-12)
        assert sample.kiss_pressure_pa == pytest.approx(kiss_pressure_pa(wear), rel=1e-12)
        if sample.phase == IN_CONTACT:
            assert sample.position_m == sample.kiss_point_m
            assert step.clutch.normal_force_n == pytest.approx(
                AREA_M2 * (sample.pressure_pa - sample.kiss_pressure_pa), rel=1e-9)
        if step.time_s > contact.time_s + 0.001:  # 100 tau_c: p_c = p
            assert step.clutch.normal_force_n == pytest.approx(
                AREA_M2 * EIGHT_BAR_PA - PRELOAD_N - SPRING_N_M * (KISS_STROKE_M + wear),
                rel=1e-9)
    assert steps[-1].actuator.wear_m > 6e-4 and not steps[-1].clutch.locked
    fresh = ClutchPlant(params)
    assert fresh.actuator.sample().wear_m == 1e-4
    assert fresh.actuator.sample().kiss_pressure_pa == pytest.approx(kiss_pressure_pa(1e-4))


def test_without_wear_per_joule_the_heat_leaves_the_kiss_point():
    plant = plant_with("electromechanical", {**FAST_SERVO, **SLIPPING,
                                             "actuator.wear_per_joule": 0.0})
    last = run(plant, 0.004, 0.02)[-1]
    assert last.clutch.heat_j > 100.0
    assert last.actuator.wear_m == 1e-4 and last.actuator.kiss_point_m == TRAVELS_M[0] + 1e-4


# --- The command each model takes ---------------------------------------------------------

@pytest.mark.parametrize("model, command", [
    ("ideal", "normal_force"), ("hydraulic", "pressure_command"),
    ("electromechanical", "position_command")])
def test_each_model_names_its_command(model, command):
    plant = plant_with(model)
    assert plant.actuator_command() == command
    assert (plant.actuator_samples() == (None,)) == (model == "ideal")


# --- Parameter rules ----------------------------------------------------------------------

HYDRAULIC = {"actuator.model": "hydraulic"}
SERVO = {"actuator.model": "electromechanical"}
CONSERVING = {"geometry.shift_linkage_control": "conserving_port"}
EM = "actuator.electromechanical."
HY = "actuator.hydraulic."


@pytest.mark.parametrize("values, name", [
    ({**HYDRAULIC, **CONSERVING}, "geometry.shift_linkage_control"),
    ({**SERVO, **CONSERVING}, "geometry.shift_linkage_control"),
    # The spring curve and the servo's travel.
    ({**SERVO, EM + "force_vector": [10.0, 400.0, 1100.0, 2000.0, 3000.0]}, EM + "force_vector"),
    ({**SERVO, EM + "force_vector": [0.0, 400.0, 300.0, 2000.0, 3000.0]}, EM + "force_vector"),
    ({**SERVO, EM + "max_travel": 0.0061}, EM + "max_travel"),
    ({**SERVO, EM + "force_vector": [0.0, 400.0, 1100.0, 2000.0]}, EM + "force_vector"),
    ({**SERVO, EM + "travel_vector": [0.002, 0.003, 0.004, 0.005, 0.006, 0.007]},
     EM + "force_vector"),
    ({**SERVO, EM + "travel_vector": [0.002, 0.002, 0.004, 0.005, 0.006]}, EM + "travel_vector"),
    ({**SERVO, EM + "travel_vector": [0.002, 0.004, 0.003, 0.005, 0.006]}, EM + "travel_vector"),
    ({**SERVO, EM + "travel_vector": [0.002], EM + "force_vector": [0.0],
      EM + "max_travel": 0.002}, EM + "travel_vector"),
    # The conductance table.
    ({**HYDRAULIC, HY + "conductance_vector": [1e-11, 2e-11, 3e-11]}, HY + "conductance_vector"),
    ({**HYDRAULIC, HY + "oil_temperature_vector": [253.15, 278.15, 298.15]},
     HY + "conductance_vector"),
    ({**HYDRAULIC, HY + "oil_temperature_vector": [253.15, 298.15, 278.15, 333.15]},
     HY + "oil_temperature_vector"),
    ({**HYDRAULIC, HY + "oil_temperature_vector": [253.15, 253.15, 298.15, 333.15]},
     HY + "oil_temperature_vector"),
    # Out of the schema's ranges.
    ({"actuator.model": "pneumatic"}, "actuator.model"),
    ({"actuator.dead_time": 0.51}, "actuator.dead_time"),
    ({"actuator.dead_time": -1e-3}, "actuator.dead_time"),
    ({"actuator.initial_wear": 0.011}, "actuator.initial_wear"),
    ({"actuator.initial_wear": -1e-6}, "actuator.initial_wear"),
    ({"actuator.wear_per_joule": 2e-6}, "actuator.wear_per_joule"),
    ({"actuator.wear_per_joule": -1e-12}, "actuator.wear_per_joule"),
    ({HY + "valve_time_constant": 1e-6}, HY + "valve_time_constant"),
    ({HY + "valve_time_constant": 11.0}, HY + "valve_time_constant"),
    ({HY + "max_pressure": 0.0}, HY + "max_pressure"),
    ({HY + "max_pressure": 2e8}, HY + "max_pressure"),
    ({HY + "piston_area": 1e-7}, HY + "piston_area"),
    ({HY + "piston_area": 2.0}, HY + "piston_area"),
    ({HY + "return_spring_preload": -1.0}, HY + "return_spring_preload"),
    ({HY + "return_spring_rate": 0.5}, HY + "return_spring_rate"),
    ({HY + "stroke_to_kiss": 0.2}, HY + "stroke_to_kiss"),
    ({HY + "stroke_to_kiss": -1e-4}, HY + "stroke_to_kiss"),
    ({HY + "conductance_vector": [1e-17, 2.2e-11, 3.6e-11, 5e-11]}, HY + "conductance_vector"),
    ({HY + "conductance_vector": [1.33e-11, 2.2e-11, 3.6e-11, 2e-6]}, HY + "conductance_vector"),
    ({HY + "oil_temperature_vector": [0.5, 278.15, 298.15, 333.15]},
     HY + "oil_temperature_vector"),
    ({HY + "oil_temperature": 1001.0}, HY + "oil_temperature"),
    ({HY + "oil_temperature": 0.5}, HY + "oil_temperature"),
    ({HY + "pressure_build_up_time_constant": 1e-6}, HY + "pressure_build_up_time_constant"),
    ({EM + "servo_time_constant": 1e-6}, EM + "servo_time_constant"),
    ({EM + "max_speed": 0.0}, EM + "max_speed"),
    ({EM + "max_speed": 101.0}, EM + "max_speed"),
    ({EM + "max_travel": 0.0}, EM + "max_travel"),
    ({EM + "travel_vector": [0.002, 0.003, 0.004, 0.005, 1.5]}, EM + "travel_vector"),
    ({EM + "travel_vector": [-0.001, 0.003, 0.004, 0.005, 0.006]}, EM + "travel_vector"),
    ({EM + "force_vector": [0.0, -400.0, 1100.0, 2000.0, 3000.0]}, EM + "force_vector"),
    ({EM + "force_vector": [0.0, 400.0, 1100.0, 2000.0, 2e7]}, EM + "force_vector"),
])
def test_refused_actuator_parameters_name_the_parameter(values, name):
    with pytest.raises(ParameterError) as refusal:
        validate(values)
    assert refusal.value.name == name
    assert f"'{name}'" in str(refusal.value)


@pytest.mark.parametrize("values", [
    {**SERVO, EM + "force_vector": [0.0, 400.0, 400.0, 2000.0, 3000.0]},  # flat: allowed
    {**SERVO, EM + "max_travel": 0.006},  # the last travel itself
    {**SERVO, EM + "travel_vector": [0.0, 0.001], EM + "force_vector": [0.0, 10.0],
     EM + "max_travel": 0.001},
    {**HYDRAULIC, HY + "oil_temperature": 1000.0},  # beyond the table: held
    {**HYDRAULIC, "actuator.dead_time": 0.5, HY + "stroke_to_kiss": 0.0},
    {**HYDRAULIC, HY + "conductance_vector": [1e-16, 1e-6],
     HY + "oil_temperature_vector": [1.0, 1000.0]},
    {**CONSERVING},  # the ideal actuator with the linkage body
])
def test_accepted_actuator_parameters(values):
    params = validate(values)
    for name, value in values.items():
        assert params[name] == (tuple(value) if isinstance(value, list) else value)


def test_replace_refuses_conserving_port_with_an_actuator_model():
    for model in ("hydraulic", "electromechanical"):
        with pytest.raises(ParameterError) as refusal:
            validate({"actuator.model": model}).replace(CONSERVING)
        assert refusal.value.name == "geometry.shift_linkage_control"
    with pytest.raises(ParameterError) as refusal:
        validate(CONSERVING).replace(HYDRAULIC)
    assert refusal.value.name in ("geometry.shift_linkage_control", "actuator.model")


@pytest.mark.parametrize("before, after", [
    ("ideal", "hydraulic"), ("hydraulic", "electromechanical"), ("electromechanical", "ideal"),
    ("hydraulic", "ideal")])
def test_replace_refuses_a_change_of_the_actuator_model(before, after):
    params = validate({"actuator.model": before})
    with pytest.raises(ParameterError) as refusal:
        params.replace({"actuator.model": after})
    assert refusal.value.name == "actuator.model"
    assert "'actuator.model'" in str(refusal.value)


def test_replace_keeps_the_model_and_takes_other_actuator_values():
    params = validate(HYDRAULIC)
    changed = params.replace({"actuator.model": "hydraulic", HY + "oil_temperature": COLD_K,
                              "actuator.dead_time": 0.01})
    assert changed["actuator.model"] == "hydraulic"
    assert changed[HY + "oil_temperature"] == COLD_K and changed["actuator.dead_time"] == 0.01
    servo = validate(SERVO).replace({EM + "max_speed": 0.5})
    assert servo[EM + "max_speed"] == 0.5


def test_a_dead_time_shortened_live_brings_a_held_command_forward():
    # 8 bar given at t = 0 behind 0.5 s; at 1 ms the dead time becomes 0 and the same value
    # is sent again: it arrives at once (due at its given step plus the new delay), not at
    # the old 0.5 s.
    plant = plant_with("hydraulic", {"actuator.dead_time": 0.5})
    run(plant, EIGHT_BAR_PA, 0.001)
    assert plant.actuator.valve_pressure_pa == 0.0
    plant.apply_live_parameters(plant.params.replace({"actuator.dead_time": 0.0}))
    steps = run(plant, EIGHT_BAR_PA, 0.1)
    # From the first step after the change: p_v = p (1 - exp(-t / tau_v)), t from 1 ms.
    expected = EIGHT_BAR_PA * -math.expm1(-0.1 / 0.02)
    assert steps[-1].valve_pa == pytest.approx(expected, rel=1e-9)


def test_an_electromechanical_joint_listed_for_an_effort_is_refused():
    with pytest.raises(ParameterError, match="joints.effort_command_joints.*position"):
        validate({"actuator.model": "electromechanical",
                  "joints.effort_command_joints": ["clutch_actuator"],
                  "joints.position_command_joints": []})
