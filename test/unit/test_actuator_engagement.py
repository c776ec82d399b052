"""The example engagement controller's actuator modes (clutch_sim.control: actuator_engagement,
hydraulic_model, electromechanical_engagement, servo_model, kiss_point), headless: their
models against the plant's actuators, the fill plan, the first-torque detection, and the
closed loop through the session, engagement after engagement, on a new clutch, a worn one
and (hydraulic) one with cold oil. The controller sees only the shaft speeds; the tests
compare what it learns with the plant's own values."""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.control.actuator_engagement import (
    ACTUATOR_FORCE_SETTINGS,
    HOLDING,
    RELEASED,
    FillSettings,
    HydraulicEngagementController,
    longest_pulse_s,
    plan_fill,
)
from clutch_sim.control.electromechanical_engagement import (
    ElectromechanicalEngagementController,
)
from clutch_sim.control.engagement import EngagementSettings
from clutch_sim.control.hydraulic_model import (
    HydraulicEstimate,
    HydraulicModel,
    HydraulicModelSettings,
)
from clutch_sim.control.kiss_point import (
    EngagementRecord,
    LearningSettings,
    first_crossing_s,
    learn,
    measured_forces_n,
)
from clutch_sim.control.profile import SlipProfile
from clutch_sim.control.servo_model import ServoEstimate, ServoModel, ServoModelSettings
from clutch_sim.model.electromechanical_actuator import ElectromechanicalActuator
from clutch_sim.model.hydraulic_actuator import HydraulicActuator
from clutch_sim.run.session import Session

PLANT = {"actuator.model": "hydraulic", "initial.base_speed": 200.0}
SERVO_PLANT = {**PLANT, "actuator.model": "electromechanical"}
CLUTCHES = {
    "new": {},
    "worn": {"actuator.initial_wear": 0.0005},  # kiss point 0.5 mm out: 1.4 bar
    "cold": {"actuator.hydraulic.oil_temperature": 253.15},  # fills 3.76 times slower
}
ENGAGEMENTS = 5
PERIOD_S = 0.001
ENGAGEMENT_S = 0.6  # from the request: fill, the 0.3 s profile, the hold
# A triggered plant applies the command that answers a state over the period after it.
TRIGGERED_FORCE = EngagementSettings(**{**ACTUATOR_FORCE_SETTINGS.__dict__,
                                         "feedforward_lead_s": 0.0005})
TRIGGERED = {"model": HydraulicModelSettings(command_latency_s=0.0), "force": TRIGGERED_FORCE}
SERVO_TRIGGERED = {"model": ServoModelSettings(command_latency_s=0.0), "force": TRIGGERED_FORCE}


def params_of(clutch: str, plant: dict = PLANT):
    return validate({**plant, **CLUTCHES[clutch]})


def truth(clutch: str) -> HydraulicEstimate:
    """The plant's kiss pressure and fill time constant (the controller never sees them)."""
    actuator = HydraulicActuator(params_of(clutch), 1e-4)
    return HydraulicEstimate(actuator.kiss_pressure_pa, actuator.stroke_time_constant_s)


# ------------------------------------------------------------------------------- the model

def plant_chamber_pa(clutch: str, command_of, periods: int) -> list[float]:
    """The plant's chamber pressure after each period under command_of(time it is given)."""
    session = Session(params_of(clutch), command_timeout_s=0.0)
    tick, pressures = session.tick(), []
    for _ in range(periods):
        session.receive("pressure_command", command_of(tick.sample.time_s))
        tick = session.tick(commands_first=True)
        pressures.append(tick.actuators[0].pressure_pa)
    return pressures


@pytest.mark.parametrize("clutch", list(CLUTCHES))
@pytest.mark.parametrize("pulse_pa, pulse_s, hold_pa", [(8e5, 0.04, 1.35e5),
                                                        (3e6, 0.03, 1.5e5),
                                                        (8e5, 1.0, 8e5)])
def test_the_model_with_the_plants_values_follows_the_plants_actuator(clutch, pulse_pa,
                                                                       pulse_s, hold_pa):
    """Through rest, fill, the kiss and contact, to within 30 Pa (0.03 N of force): the
    controller's model has the plant's structure; only its two estimates can be wrong."""
    periods = 200

    def command_of(time_s: float) -> float:
        return pulse_pa if time_s < pulse_s - 1e-9 else hold_pa

    plant = plant_chamber_pa(clutch, command_of, periods)
    model = HydraulicModel(HydraulicModelSettings(command_latency_s=0.0), truth(clutch))
    commands = [(k * PERIOD_S, command_of(k * PERIOD_S)) for k in range(periods)]
    intervals = model.run(commands, [(k + 1) * PERIOD_S for k in range(periods)])
    assert max(abs(i.chamber_pa - p) for i, p in zip(intervals, plant, strict=True)) < 30.0


def test_the_pressure_to_force_map_is_the_piston_area_beyond_the_kiss_pressure():
    model = HydraulicModel(HydraulicModelSettings(), HydraulicEstimate(1.4e5, 1.0))
    assert model.force_n(1.4e5 + 2e5) == pytest.approx(200.0)
    assert model.force_n(1.2e5) == 0.0
    assert model.pressure_for_force_pa(200.0) == pytest.approx(3.4e5)


# -------------------------------------------------------------------- the first torque

def test_the_first_torque_is_interpolated_where_the_force_reaches_the_threshold():
    assert first_crossing_s([0.0, 1.0, 2.0, 3.0], [0.0, 10.0, 30.0, 50.0], 20.0) == 1.5
    assert first_crossing_s([0.0, 1.0], [25.0, 30.0], 20.0) == 0.0  # from the start
    assert first_crossing_s([0.0, 1.0], [0.0, 19.0], 20.0) is None


def test_the_measured_force_is_the_deceleration_beyond_the_free_running_one():
    """A slip falling at 2 rad/s^2 of drag, then from 0.05 s also at c F / J_red with
    F = 300 N: the drag is measured in the free-running window and taken off."""
    force = EngagementSettings()
    settings = LearningSettings()
    rate_per_n = force.torque_per_force_m / force.reduced_inertia_kg_m2
    record, slip = EngagementRecord(), 200.0
    for k in range(100):
        record.times_s.append(k * PERIOD_S)
        record.slips_rad_s.append(slip)
        slip -= (2.0 + (rate_per_n * 300.0 if k >= 50 else 0.0)) * PERIOD_S
    forces = measured_forces_n(record, settings, force)
    assert forces[:50] == pytest.approx([0.0] * 50, abs=1e-6)
    assert forces[50:] == pytest.approx([300.0] * 49, rel=1e-9)
    ends_s = record.times_s[1:]
    # The force shows in the interval ending at 0.051 s; interpolated from 0.050 s.
    assert first_crossing_s(ends_s, forces, settings.first_torque_force_n) == pytest.approx(
        0.05 + 20.0 / 300.0 * PERIOD_S)


def test_an_engagement_without_slip_teaches_nothing():
    record = EngagementRecord([0.0, 0.001, 0.002], [0.0, 0.0, 0.0],
                              [(0.0, 8e5), (0.001, 8e5), (0.002, 8e5)])
    lesson = learn(record, HydraulicModelSettings(), HydraulicEstimate(), LearningSettings(),
                   EngagementSettings())
    assert lesson.estimate == HydraulicEstimate() and lesson.measured_first_torque_s is None


# ------------------------------------------------------------------------------ the fill

def kiss_time_s(plan, model_settings: HydraulicModelSettings, estimate) -> float:
    """When the model's chamber reaches the kiss pressure under the plan (0.1 ms)."""
    model = HydraulicModel(model_settings, estimate)
    times_s = [k * 1e-4 for k in range(1, 2000)]
    intervals = model.run([(0.0, plan.pressure_pa), (plan.pulse_s, plan.hold_pa)], times_s)
    return next(i.end_s for i in intervals if i.chamber_pa >= estimate.kiss_pressure_pa)


def test_the_fill_is_calibrated_at_8_bar_on_a_new_clutch_with_warm_oil():
    fill, model = FillSettings(), HydraulicModelSettings()
    plan = plan_fill(fill, model, fill.initial_estimate(), ACTUATOR_FORCE_SETTINGS
                     .contact_force_n)
    assert plan.pressure_pa == 8e5 and 0.0 < plan.pulse_s < longest_pulse_s(fill, model)
    assert plan.hold_pa == pytest.approx(1.3e5 + 5.0 / 1e-3)  # the contact force's
    assert kiss_time_s(plan, model, fill.initial_estimate()) == pytest.approx(
        fill.fill_time_s, abs=1e-4)


@pytest.mark.parametrize("clutch", ["worn", "cold"])
def test_a_fill_that_needs_more_keeps_the_longest_pulse_and_raises_its_pressure(clutch):
    """The worn clutch's longer stroke and the cold oil's slower flow: longer than the valve
    can settle from at 8 bar, so the pulse keeps its longest and its pressure rises (the
    cold oil's to 23 bar of the 30 allowed); the kiss still comes at fill_time_s."""
    fill, model, estimate = FillSettings(), HydraulicModelSettings(), truth(clutch)
    plan = plan_fill(fill, model, estimate, ACTUATOR_FORCE_SETTINGS.contact_force_n)
    assert plan.pulse_s == longest_pulse_s(fill, model)
    assert fill.fill_pressure_pa < plan.pressure_pa < fill.max_pressure_pa
    assert kiss_time_s(plan, model, estimate) == pytest.approx(fill.fill_time_s, abs=1e-4)


def test_a_fill_beyond_the_maximum_pressure_runs_on_at_the_maximum():
    fill, model = FillSettings(), HydraulicModelSettings()
    estimate = HydraulicEstimate(1.3e5, 10.0)  # ten times slower than new
    plan = plan_fill(fill, model, estimate, ACTUATOR_FORCE_SETTINGS.contact_force_n)
    assert plan.pressure_pa == fill.max_pressure_pa
    assert plan.pulse_s > longest_pulse_s(fill, model)


@pytest.mark.parametrize("changes, message", [
    ({"fill_pressure_pa": 4e6}, "fill_pressure_pa = 4000000.0: must be at most max_pressure"),
    ({"fill_time_s": 0.0}, "fill_time_s = 0.0: must be finite and > 0"),
    ({"kiss_pressure_pa": math.nan}, "kiss_pressure_pa = nan: must be finite"),
])
def test_invalid_fill_settings_are_refused_by_name(changes, message):
    with pytest.raises(ValueError, match=message):
        FillSettings(**changes)


def test_invalid_model_and_learning_settings_are_refused_by_name():
    with pytest.raises(ValueError, match="valve_time_constant_s = 0.0: must be positive"):
        HydraulicModelSettings(valve_time_constant_s=0.0)
    with pytest.raises(ValueError, match=r"adaptation_gain = 1.5: must be in \(0, 1\]"):
        LearningSettings(adaptation_gain=1.5)


# ------------------------------------------------------------------ the profile's derivatives

def test_the_profiles_acceleration_and_jerk_are_its_derivatives():
    """The feedforward through the actuator's lags uses them (TorqueLaw)."""
    profile, step_s = SlipProfile(-200.0, 0.1, 0.3), 1e-6
    for time_s in [0.1 + 0.3 * i / 100 for i in range(1, 100)]:
        rate = (profile.slip_rate_rad_s2(time_s + step_s)
                - profile.slip_rate_rad_s2(time_s - step_s)) / (2 * step_s)
        assert profile.slip_acceleration_rad_s3(time_s) == pytest.approx(rate, rel=1e-6,
                                                                          abs=1e-3)
        acceleration = (profile.slip_acceleration_rad_s3(time_s + step_s)
                        - profile.slip_acceleration_rad_s3(time_s - step_s)) / (2 * step_s)
        assert profile.slip_jerk_rad_s4(time_s) == pytest.approx(acceleration, rel=1e-6,
                                                                 abs=1e-1)
    for time_s in (0.0, 0.1, 0.4, 0.5):
        assert profile.slip_acceleration_rad_s3(time_s) == 0.0
        assert profile.slip_jerk_rad_s4(time_s) == 0.0


# ----------------------------------------------------------------------- the closed loop

def engage(controller, clutch: str, commands_first: bool = True,
           plant: dict = PLANT) -> dict:
    """One engagement from the plant's initial state, the controller re-armed: first torque
    and lock on the plant (its engaged and locked flags) from the request, and every
    command."""
    session = Session(params_of(clutch, plant), command_timeout_s=0.0)
    command_name = "pressure_command" if plant is PLANT else "position_command"
    tick = session.tick()
    request_s = tick.sample.time_s
    controller.arm()
    first_s = lock_s = None
    commands = []
    while tick.sample.time_s - request_s < ENGAGEMENT_S:
        sample = tick.sample
        command = controller.command(sample.time_s, sample.base_speed_rad_s,
                                     sample.follower_speed_rad_s)
        commands.append(command)
        session.receive(command_name, command)
        tick = session.tick(commands_first=commands_first)
        if first_s is None and tick.sample.engaged:
            first_s = tick.sample.time_s - request_s
        if lock_s is None and tick.sample.locked:
            lock_s = tick.sample.time_s - request_s
    return {"first_torque_s": first_s, "lock_s": lock_s, "commands": commands,
            "locked_at_end": tick.sample.locked}


def engagements(clutch: str, settings: dict, commands_first: bool = True,
                count: int = ENGAGEMENTS, servo: bool = False):
    kind = ElectromechanicalEngagementController if servo else HydraulicEngagementController
    controller = kind(**settings)
    plant = SERVO_PLANT if servo else PLANT
    return controller, [engage(controller, clutch, commands_first, plant)
                        for _ in range(count)]


@pytest.fixture(scope="module")
def triggered():
    """Every clutch's engagements, as a triggered plant runs them."""
    return {clutch: engagements(clutch, TRIGGERED) for clutch in CLUTCHES}


def test_the_calibrated_controller_engages_a_new_clutch_alike_every_time(triggered):
    controller, runs = triggered["new"]
    first = runs[0]
    # The kiss where the fill plans it, the lock at the profile's end give or take 20 ms.
    assert first["first_torque_s"] == pytest.approx(FillSettings().fill_time_s, abs=0.002)
    assert first["lock_s"] == pytest.approx(FillSettings().fill_time_s + 0.3, abs=0.02)
    for run in runs[1:]:
        assert run["first_torque_s"] == pytest.approx(first["first_torque_s"], abs=1e-9)
        assert run["lock_s"] == pytest.approx(first["lock_s"], abs=1e-9)
    # What it learns of the new clutch is what it was calibrated with.
    assert controller.estimate.kiss_pressure_pa == pytest.approx(1.3e5, abs=10.0)
    assert controller.estimate.fill_time_constant_s == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("clutch", ["worn", "cold"])
def test_the_controller_learns_a_worn_clutch_and_cold_oil_within_five_engagements(triggered,
                                                                                 clutch):
    baseline = triggered["new"][1][0]
    controller, runs = triggered[clutch]
    # Un-adapted, the plant shows it: the first torque comes 55 ms (worn), 120 ms (cold)
    # later than on the new clutch.
    assert runs[0]["first_torque_s"] >= baseline["first_torque_s"] + 0.010
    # From the second engagement on (one lesson) it engages as the new clutch.
    for run in runs[1:]:
        assert run["first_torque_s"] == pytest.approx(baseline["first_torque_s"], abs=0.005)
        assert run["lock_s"] == pytest.approx(baseline["lock_s"], abs=0.020)
    # It learnt the plant's values from the slip alone.
    plant = truth(clutch)
    assert controller.estimate.kiss_pressure_pa == pytest.approx(plant.kiss_pressure_pa,
                                                                 abs=10.0)
    assert controller.estimate.fill_time_constant_s == pytest.approx(
        plant.fill_time_constant_s, rel=1e-3)
    # Its model now expects the first torque when it comes.
    lesson = controller.lessons[-1]
    assert lesson.expected_first_torque_s == pytest.approx(lesson.measured_first_torque_s,
                                                           abs=1e-4)


@pytest.mark.parametrize("clutch", list(CLUTCHES))
def test_every_command_is_a_pressure_the_plant_takes_and_the_clutch_stays_locked(triggered,
                                                                                clutch):
    for run in triggered[clutch][1]:
        assert all(0.0 <= p <= FillSettings().max_pressure_pa for p in run["commands"])
        assert run["locked_at_end"]


def test_a_realtime_plant_is_learnt_the_same_way_with_the_default_settings():
    """A realtime plant applies each command at its next tick: the default latency (1 ms)
    and feedforward lead (1.5 ms) are for it."""
    _, new = engagements("new", {}, commands_first=False, count=1)
    controller, cold = engagements("cold", {}, commands_first=False, count=3)
    assert cold[0]["first_torque_s"] >= new[0]["first_torque_s"] + 0.010
    assert cold[-1]["first_torque_s"] == pytest.approx(new[0]["first_torque_s"], abs=0.005)
    assert cold[-1]["lock_s"] == pytest.approx(new[0]["lock_s"], abs=0.020)


# ------------------------------------------------------------------ re-arming, releasing

def test_release_opens_the_clutch_and_arm_starts_again_with_what_was_learnt():
    controller = HydraulicEngagementController(**TRIGGERED)
    engage(controller, "worn")
    learnt = controller.estimate
    assert controller.phase == HOLDING and len(controller.lessons) == 1
    controller.release()
    assert controller.command(10.0, 66.0, 66.0) == 0.0
    assert controller.phase == RELEASED and controller.estimate == learnt
    controller.arm()
    assert controller.command(11.0, 200.0, 0.0) == controller.plan.pressure_pa
    assert controller.engagements == 2 and controller.record.times_s == [0.0]
    # Re-armed in the middle of an engagement: it starts again and learns nothing of it.
    controller.command(11.001, 200.0, 0.0)
    controller.arm()
    controller.command(11.002, 200.0, 0.0)
    assert controller.engagements == 3 and len(controller.lessons) == 1
    assert controller.estimate == learnt


# --------------------------------------------------------------------- the electromechanical

def test_the_servo_model_with_the_plants_values_follows_the_plants_actuator():
    """Travel exactly (the same servo law at the same step), force to within the plant's
    threshold (1 N: below it the plant applies none)."""

    def command_of(time_s: float) -> float:
        return 0.0035 if time_s < 0.05 - 1e-9 else 0.0025

    for clutch in ("new", "worn"):
        params = params_of(clutch, SERVO_PLANT)
        wear_m = ElectromechanicalActuator(params, 1e-4).wear_m
        session = Session(params, command_timeout_s=0.0)
        tick, plant = session.tick(), []
        for _ in range(150):
            session.receive("position_command", command_of(tick.sample.time_s))
            tick = session.tick(commands_first=True)
            plant.append((tick.actuators[0].position_m, tick.sample.normal_force_n))
        model = ServoModel(ServoModelSettings(command_latency_s=0.0), ServoEstimate(wear_m))
        intervals = model.run([(k * PERIOD_S, command_of(k * PERIOD_S)) for k in range(150)],
                              [(k + 1) * PERIOD_S for k in range(150)])
        for interval, (travel_m, force_n) in zip(intervals, plant, strict=True):
            assert interval.travel_m == pytest.approx(travel_m, abs=1e-12)
            assert model.force_n(interval.travel_m) == pytest.approx(force_n, abs=1.0)


def test_the_force_curve_and_its_inverse_move_out_with_the_wear():
    model = ServoModel(ServoModelSettings(), ServoEstimate(0.0005))
    assert model.kiss_point_m == pytest.approx(0.0025)
    assert model.force_n(0.0025) == 0.0 and model.force_n(0.003) == pytest.approx(200.0)
    for force_n in (0.0, 200.0, 750.0, 2999.0):
        assert model.force_n(model.travel_for_force_m(force_n)) == pytest.approx(force_n)


@pytest.fixture(scope="module")
def servo_triggered():
    return {clutch: engagements(clutch, SERVO_TRIGGERED, servo=True)
            for clutch in ("new", "worn")}


def test_the_servo_controller_learns_where_a_worn_clutchs_kiss_point_is(servo_triggered):
    _, new = servo_triggered["new"]
    controller, worn = servo_triggered["worn"]
    baseline = new[0]
    assert baseline["first_torque_s"] == pytest.approx(FillSettings().fill_time_s, abs=0.002)
    assert all(run["first_torque_s"] == baseline["first_torque_s"] for run in new)
    # 0.5 mm further out, at 10 mm/s of approach: the torque comes tens of ms later.
    assert worn[0]["first_torque_s"] >= baseline["first_torque_s"] + 0.010
    for run in worn[1:]:
        assert run["first_torque_s"] == pytest.approx(baseline["first_torque_s"], abs=0.005)
        assert run["lock_s"] == pytest.approx(baseline["lock_s"], abs=0.020)
    assert controller.estimate.wear_m == pytest.approx(0.0005, abs=1e-6)
    for run in worn + new:
        assert all(0.0 <= x <= 0.006 for x in run["commands"]) and run["locked_at_end"]
