"""The plant against closed-form results: momentum, energy, lock and unlock times."""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import ClutchPlant, Inputs
from clutch_sim.model.stop import StateLimitError

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)


def make_plant(**values) -> ClutchPlant:
    return ClutchPlant(validate(values))


def run(plant: ClutchPlant, duration_s: float, inputs_at) -> list:
    """Step one internal step at a time with inputs evaluated at the step midpoint (exact for
    linear ramps); returns the sample after each step."""
    samples = []
    for _ in range(round(duration_s / plant.dt_s)):
        plant.set_inputs(inputs_at(plant.time_s + 0.5 * plant.dt_s))
        plant.advance(1)
        samples.append(plant.sample())
    return samples


def first_time(samples, predicate) -> float:
    return next(s.time_s for s in samples if predicate(s))


def test_effective_radius_uniform_pressure():
    do, di, alpha = 0.150, 0.100, math.radians(12.0)
    expected = (do**3 - di**3) / (3 * math.sin(alpha) * (do**2 - di**2))
    assert RADIUS_M == pytest.approx(expected, rel=1e-15)
    assert 0.30 < RADIUS_M < 0.31  # the cone's wedge action: r_eff > do / 2


def test_force_ramp_lock_time_speed_heat_and_temperature():
    jb, jf, w0 = 0.1, 0.2, 200.0
    kk, ramp_n_s, t0 = 0.3, 5000.0, 0.05
    plant = make_plant(**{"plant.base_inertia": jb, "plant.follower_inertia": jf,
                          "initial.base_speed": w0, "friction.threshold_force": 0.0})
    samples = run(plant, 0.5, lambda t: Inputs(normal_force_n=max(0.0, ramp_n_s * (t - t0))))
    # |w| falls by kK r (1/JB + 1/JF) * integral of FN = kK r (1/JB + 1/JF) R (t - t0)^2 / 2.
    gain = kk * RADIUS_M * (1 / jb + 1 / jf)
    lock_time = t0 + math.sqrt(2 * w0 / (gain * ramp_n_s))
    assert first_time(samples, lambda s: s.locked) == pytest.approx(lock_time, abs=2 * plant.dt_s)
    common_speed = jb * w0 / (jb + jf)
    final = samples[-1]
    assert final.base_speed_rad_s == pytest.approx(common_speed, rel=1e-12)
    assert final.follower_speed_rad_s == final.base_speed_rad_s
    kinetic_energy_lost = 0.5 * jb * w0**2 - 0.5 * (jb + jf) * common_speed**2
    assert final.heat_j == pytest.approx(kinetic_energy_lost, rel=0.005)
    assert final.heat_j == pytest.approx(kinetic_energy_lost, rel=1e-9)  # exact by design
    assert final.temperature_k - 300.0 == pytest.approx(final.heat_j / 50.0, rel=1e-12)


def test_slipping_torque_and_power_follow_the_reference_formulas():
    plant = make_plant(**{"initial.base_speed": 100.0})
    plant.set_inputs(Inputs(normal_force_n=1000.0))
    sample = plant.sample()
    kinetic_nm = 0.3 * 1000.0 * RADIUS_M
    # The follower is slower (w < 0), so the clutch drags it forward.
    assert sample.clutch_torque_nm == pytest.approx(kinetic_nm, rel=1e-12)
    assert sample.power_w == pytest.approx(100.0 * kinetic_nm, rel=1e-12)
    assert sample.engaged and not sample.locked


def test_drive_torque_ramp_unlocks_at_the_static_limit():
    jb, jf, force_n, ramp_nm_s = 0.1, 0.2, 500.0, 200.0
    # The ramp spins the base up and heats the clutch far past its limit once it slips.
    plant = make_plant(**{"initial.locked": True, "plant.base_inertia": jb,
                          "plant.follower_inertia": jf, "limits.max_temperature": 1e5})
    samples = run(plant, 3.0,
                  lambda t: Inputs(normal_force_n=force_n, drive_torque_nm=ramp_nm_s * t))
    static_nm = 0.35 * force_n * RADIUS_M
    # Locked: the follower needs tau_c = JF tau_drive / (JB + JF); it slips past tau_S.
    unlock_time = static_nm * (jb + jf) / (jf * ramp_nm_s)
    unlocked = [s for s in samples if not s.locked]
    assert unlocked[0].time_s == pytest.approx(unlock_time, abs=2 * plant.dt_s)
    locked_before = [s for s in samples if s.time_s < unlock_time - 2 * plant.dt_s]
    assert all(s.locked for s in locked_before)
    # (the inputs held at a sample are those of the step that ended there, at t - dt/2)
    last = locked_before[-1]
    assert last.clutch_torque_nm == pytest.approx(
        jf * ramp_nm_s * (last.time_s - plant.dt_s / 2) / (jb + jf), rel=1e-9)
    # The base runs ahead (w < 0) and the torque drops to the kinetic value.
    after = unlocked[5]
    assert after.slip_rad_s < 0.0
    assert after.clutch_torque_nm == pytest.approx(0.3 * force_n * RADIUS_M, rel=1e-12)


def test_load_torque_unlocks_towards_negative_follower_slip():
    plant = make_plant(**{"initial.locked": True, "initial.base_speed": 10.0,
                          "initial.follower_speed": 10.0})
    static_nm = 0.35 * 100.0 * RADIUS_M
    # Locked, tau_c = JB tau_load / (JB + JF) = tau_load / 3: here 1.5 tau_S.
    plant.set_inputs(Inputs(normal_force_n=100.0, load_torque_nm=3.0 * static_nm * 1.5))
    plant.advance(20)
    assert not plant.locked
    assert plant.follower_speed_rad_s < plant.base_speed_rad_s


@pytest.mark.parametrize("command_n", [0.0, 5.0, 10.0])
def test_no_friction_torque_at_or_below_the_threshold(command_n):
    plant = make_plant(**{"initial.base_speed": 50.0, "friction.threshold_force": 10.0})
    plant.set_inputs(Inputs(normal_force_n=command_n))
    plant.advance(1000)
    sample = plant.sample()
    assert sample.clutch_torque_nm == 0.0 and sample.normal_force_n == 0.0
    assert not sample.engaged
    assert (sample.base_speed_rad_s, sample.follower_speed_rad_s) == (50.0, 0.0)
    assert sample.heat_j == 0.0


def test_just_above_the_threshold_the_force_applies():
    plant = make_plant(**{"initial.base_speed": 50.0, "friction.threshold_force": 10.0})
    plant.set_inputs(Inputs(normal_force_n=10.5))
    sample = plant.sample()
    assert sample.normal_force_n == 10.5
    assert sample.clutch_torque_nm == pytest.approx(0.3 * 10.5 * RADIUS_M)


def test_negative_normal_force_reads_as_zero():
    plant = make_plant(**{"initial.base_speed": 50.0})
    plant.set_inputs(Inputs(normal_force_n=-500.0))
    assert plant.sample().normal_force_n == 0.0
    plant.advance(100)
    assert plant.base_speed_rad_s == 50.0


def test_viscous_drag_decays_slip_exponentially():
    jb, jf, drag = 0.1, 0.2, 0.05
    plant = make_plant(**{"initial.base_speed": 100.0, "friction.viscous_drag_coefficient": drag,
                          "plant.base_inertia": jb, "plant.follower_inertia": jf})
    plant.advance(10000)
    expected_slip = -100.0 * math.exp(-drag * (1 / jb + 1 / jf) * 1.0)
    assert plant.follower_speed_rad_s - plant.base_speed_rad_s == pytest.approx(expected_slip,
                                                                                 rel=2e-4)
    assert jb * plant.base_speed_rad_s + jf * plant.follower_speed_rad_s == pytest.approx(10.0)


def test_shaft_damping_when_locked_decays_the_common_speed():
    plant = make_plant(**{"initial.locked": True, "initial.base_speed": 100.0,
                          "initial.follower_speed": 100.0, "plant.base_damping": 0.03,
                          "plant.follower_damping": 0.06})
    plant.set_inputs(Inputs(normal_force_n=1000.0))
    plant.advance(10000)
    assert plant.locked
    assert plant.base_speed_rad_s == pytest.approx(100.0 * math.exp(-0.09 / 0.3), rel=2e-4)


def test_conductance_relaxes_temperature_to_ambient():
    plant = make_plant(**{"thermal.initial_temperature": 400.0,
                          "thermal.ambient_temperature": 300.0,
                          "thermal.ambient_conductance": 25.0, "thermal.mass": 50.0})
    plant.advance(10000)
    assert plant.temperature_k == pytest.approx(300.0 + 100.0 * math.exp(-0.5), rel=1e-4)


def test_initially_locked_clutch_without_force_releases():
    plant = make_plant(**{"initial.locked": True, "initial.base_speed": 5.0,
                          "initial.follower_speed": 5.0})
    plant.set_inputs(Inputs(drive_torque_nm=1.0))
    plant.advance(1000)
    assert not plant.locked
    assert plant.follower_speed_rad_s == 5.0
    assert plant.base_speed_rad_s == pytest.approx(5.0 + 1.0 / 0.1 * 0.1)


def test_temperature_model_uses_static_coefficient_at_the_current_temperature():
    # kS(T) linear between 300 K (0.40) and 400 K (0.30): at 350 K the static limit is 0.35.
    values = {"friction.model": "temperature", "friction.temperature_vector": [300.0, 400.0],
              "friction.kinetic_coefficient_vector": [0.30, 0.20],
              "friction.static_coefficient_vector": [0.40, 0.30],
              "thermal.initial_temperature": 350.0, "initial.locked": True}
    static_nm = 0.35 * 100.0 * RADIUS_M
    for factor, stays_locked in ((0.99, True), (1.01, False)):
        plant = make_plant(**values)
        # tau_c = JF tau_drive / (JB + JF) = 2/3 tau_drive
        plant.set_inputs(Inputs(normal_force_n=100.0, drive_torque_nm=1.5 * static_nm * factor))
        plant.advance(5)
        assert plant.locked is stays_locked
    slipping = plant.sample()
    assert abs(slipping.clutch_torque_nm) == pytest.approx(0.25 * 100.0 * RADIUS_M, rel=1e-3)


def test_velocity_model_torque_follows_the_table_at_the_slip_speed():
    values = {"friction.model": "velocity", "friction.relative_velocity_vector": [0.0, 100.0],
              "friction.kinetic_coefficient_vector": [0.3, 0.2], "initial.base_speed": 60.0}
    plant = make_plant(**values)
    plant.set_inputs(Inputs(normal_force_n=200.0))
    assert plant.sample().clutch_torque_nm == pytest.approx(0.24 * 200.0 * RADIUS_M, rel=1e-12)


WIDEST_LIMITS = {"limits.max_force": 1e9, "limits.max_torque": 1e9, "limits.max_speed": 1e7,
                 "limits.max_temperature": 1e5}


@pytest.mark.parametrize("values", [
    {"shift_linkage.stop_stiffness": 1e10, "shift_linkage.mass": 1e-4,
     "shift_linkage.stop_damping": 1e8, "geometry.shift_linkage_control": "conserving_port"},
    {"plant.base_inertia": 1e-6, "plant.follower_inertia": 1e-6, "plant.base_damping": 1e4,
     "friction.viscous_drag_coefficient": 1e4, "initial.base_speed": 1e4},
    {"thermal.mass": 1e-3, "thermal.ambient_conductance": 1e6, "initial.base_speed": 1e3},
    {"geometry.outer_diameter": 10.0, "geometry.inner_diameter": 9.999,
     "geometry.half_angle": 1.0, "friction.static_coefficient": 2.0,
     "friction.kinetic_coefficient": 1.9, "plant.base_inertia": 1e-6,
     "initial.base_speed": 1e7},
])
def test_extreme_valid_parameters_keep_the_state_finite(values):
    """At the edges of every range, with the largest accepted commands, the state stays
    finite; where it leaves the limits the plant says so instead of going on."""
    plant = make_plant(**WIDEST_LIMITS, **values)
    plant.set_inputs(Inputs(normal_force_n=1e9, shift_force_n=1e9, drive_torque_nm=1e9,
                            load_torque_nm=-1e9))
    for _ in range(50):
        try:
            plant.advance(100)
        except StateLimitError as error:
            assert "beyond limits.max_" in str(error)
            break
        assert all(math.isfinite(v) for v in plant.sample() if isinstance(v, float))
    assert all(math.isfinite(v) for v in (plant.base_speed_rad_s, plant.follower_speed_rad_s,
                                          plant.temperature_k, plant.heat_j))


def test_a_speed_beyond_its_limit_stops_the_plant_at_that_step():
    """A free base shaft under a constant drive torque: w(t) = w0 + tau t / J_B, so it
    passes limits.max_speed = 1000 rad/s at t = (1000 - w0) J_B / tau = 0.5 s (the speed
    rises 0.1 rad/s a step, from w0 = 500.05 to 1000.05 at the breach)."""
    plant = make_plant(**{"limits.max_speed": 1000.0, "initial.base_speed": 500.05,
                          "plant.base_inertia": 0.1})
    plant.set_inputs(Inputs(drive_torque_nm=100.0))
    with pytest.raises(StateLimitError, match=r"base shaft speed 1000\.\d+ rad/s is beyond "
                                              r"limits.max_speed \(1000 rad/s\)"):
        plant.advance(10_000)
    assert plant.time_s == pytest.approx(0.5, abs=2 * plant.dt_s)


def test_non_finite_inputs_are_refused_by_the_model():
    plant = make_plant()
    with pytest.raises(ValueError, match="normal_force_n"):
        plant.set_inputs(Inputs(normal_force_n=math.nan))
