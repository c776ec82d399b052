"""The temperature and velocity dependent friction model, kK(T, |w|) and kS(T), run through
the plant: the reported torque, the static limit and the heating against hand-computed values.

The hand interpolation below is written out here on purpose (not clutch_sim.model.tables): on
the cell T_i <= T <= T_i+1, v_j <= |w| <= v_j+1, with u = (T - T_i) / (T_i+1 - T_i) and
s = (|w| - v_j) / (v_j+1 - v_j),
    kK = (1-u)(1-s) K[i][j] + (1-u) s K[i][j+1] + u (1-s) K[i+1][j] + u s K[i+1][j+1],
and kS(T) = (1-u) S[i] + u S[i+1]. The table is chosen non-separable (K[i][j] - K[i][j+1] -
K[i+1][j] + K[i+1][j+1] != 0 in every cell), so the bilinear cross term matters.
"""

import bisect
from pathlib import Path

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.config.params_file import load_params
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import ClutchPlant, Inputs

SHIPPED = Path(__file__).resolve().parents[2] / "config" / "friction_temperature_velocity.yaml"
RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
JB, JF = 0.1, 0.2
TEMPERATURES_K = [290.0, 320.0, 360.0]
SPEEDS_RAD_S = [0.0, 40.0, 100.0, 250.0]
KINETIC = [[0.40, 0.36, 0.33, 0.30],  # at 290 K
           [0.37, 0.34, 0.30, 0.28],  # at 320 K
           [0.30, 0.29, 0.26, 0.22]]  # at 360 K
STATIC = [0.46, 0.42, 0.35]
FORCE_N = 800.0
DRAG_NM_S = 0.02
THERMAL_MASS_J_K = 20.0
W0 = 200.0  # initial base speed, rad/s; the follower starts at rest


def friction_values(**overrides) -> dict:
    return {"friction.model": "temperature_velocity", "friction.interpolation": "linear",
            # any query outside the table raises: the test stays on the breakpoints it checks
            "friction.extrapolation": "error",
            "friction.temperature_vector": TEMPERATURES_K,
            "friction.relative_velocity_vector": SPEEDS_RAD_S,
            "friction.kinetic_coefficient_matrix": [k for row in KINETIC for k in row],
            "friction.static_coefficient_vector": STATIC,
            "friction.threshold_force": 0.0,
            "thermal.mass": THERMAL_MASS_J_K, "thermal.initial_temperature": 290.0,
            "thermal.ambient_conductance": 0.0,
            "plant.base_inertia": JB, "plant.follower_inertia": JF, **overrides}


def cell(breakpoints, x) -> tuple[int, float]:
    """(index of the interval holding x, fraction of the way along it)."""
    assert breakpoints[0] <= x <= breakpoints[-1], x
    i = min(bisect.bisect_right(breakpoints, x) - 1, len(breakpoints) - 2)
    return i, (x - breakpoints[i]) / (breakpoints[i + 1] - breakpoints[i])


def kinetic_by_hand(temperature_k: float, speed_rad_s: float, temperatures=TEMPERATURES_K,
                    speeds=SPEEDS_RAD_S, kinetic=KINETIC) -> float:
    i, u = cell(temperatures, temperature_k)
    j, s = cell(speeds, speed_rad_s)
    return ((1 - u) * (1 - s) * kinetic[i][j] + (1 - u) * s * kinetic[i][j + 1]
            + u * (1 - s) * kinetic[i + 1][j] + u * s * kinetic[i + 1][j + 1])


def static_by_hand(temperature_k: float, temperatures=TEMPERATURES_K, static=STATIC) -> float:
    i, u = cell(temperatures, temperature_k)
    return (1 - u) * static[i] + u * static[i + 1]


def test_the_chosen_table_is_non_separable_and_the_hand_interpolation_is_right():
    for i in range(len(TEMPERATURES_K) - 1):
        for j in range(len(SPEEDS_RAD_S) - 1):
            cross = KINETIC[i][j] - KINETIC[i][j + 1] - KINETIC[i + 1][j] + KINETIC[i + 1][j + 1]
            assert abs(cross) > 1e-3, (i, j)
    # cell centre: the mean of the four corners; on a breakpoint: the value there
    assert kinetic_by_hand(305.0, 20.0) == pytest.approx((0.40 + 0.36 + 0.37 + 0.34) / 4)
    assert kinetic_by_hand(320.0, 100.0) == 0.30
    assert static_by_hand(340.0) == pytest.approx((0.42 + 0.35) / 2)
    validate(friction_values())


def engagement(drag_nm_s: float = DRAG_NM_S):
    """Base at W0, follower at rest, constant FN, insulated clutch: the clutch slips, heats
    and slows until it locks. Returns the plant and the sample before the first step and
    after every step up to the lock."""
    plant = ClutchPlant(validate(friction_values(**{
        "initial.base_speed": W0, "friction.viscous_drag_coefficient": drag_nm_s})))
    plant.set_inputs(Inputs(normal_force_n=FORCE_N))
    samples = [plant.sample()]
    while not plant.locked:
        assert plant.time_s < 1.0, "the engagement should lock well within 1 s"
        plant.advance(1)
        samples.append(plant.sample())
    return plant, samples


def kinetic_torque_by_hand(sample) -> float:
    """tau_K = kK(T, |w|) FN r_eff at the sample's temperature and slip."""
    return kinetic_by_hand(sample.temperature_k, abs(sample.slip_rad_s)) * FORCE_N * RADIUS_M


def test_slipping_torque_and_power_follow_kk_of_the_current_temperature_and_slip():
    """While slipping tau_c = -sgn(w) kK(T, |w|) FN r_eff - c_visc w, with kK interpolated at
    the plant's present temperature and slip, at every step as the clutch heats from 290 K
    past the 320 K row and slows through the 100 and 40 rad/s columns. The published power is
    the friction power |w tau_K| (block reference), without the drag term."""
    _, samples = engagement()
    slipping = samples[:-1]
    cells = {(cell(TEMPERATURES_K, s.temperature_k)[0], cell(SPEEDS_RAD_S, -s.slip_rad_s)[0])
             for s in slipping}
    assert cells >= {(0, 2), (1, 2), (1, 1), (1, 0)}  # four cells of the table visited
    for before, after in zip(slipping, slipping[1:], strict=False):
        assert after.temperature_k > before.temperature_k  # heats ...
        assert before.slip_rad_s < after.slip_rad_s < 0.0  # ... and slows, base ahead
    for sample in slipping:
        w = sample.slip_rad_s
        tau_k = kinetic_torque_by_hand(sample)
        assert not sample.locked and sample.engaged
        assert sample.clutch_torque_nm == pytest.approx(tau_k - DRAG_NM_S * w, rel=1e-12)
        assert sample.power_w == pytest.approx(-w * tau_k, rel=1e-12)


def test_temperature_rise_integrates_the_friction_power():
    """Insulated (G = 0): C dT/dt = |w tau_K|, so C (T - T0) is the heat, exactly, at every
    instant. The scheme holds tau_K (taken at the step's start state, the sample before it)
    over a step and integrates the slip by its mean, so the heat after n steps is
    sum tau_K,k (|w_k| + |w_k+1|) / 2 dt over the steps k < n, with tau_K,k by hand."""
    plant, samples = engagement()
    dt = plant.dt_s
    expected_heat_j = 0.0
    for before, after in zip(samples, samples[1:-1], strict=False):  # every whole slip step
        expected_heat_j += (kinetic_torque_by_hand(before)
                            * 0.5 * (abs(before.slip_rad_s) + abs(after.slip_rad_s)) * dt)
        assert after.heat_j == pytest.approx(expected_heat_j, rel=1e-10)
    for sample in samples:
        assert sample.heat_j == pytest.approx(
            THERMAL_MASS_J_K * (sample.temperature_k - 290.0), rel=1e-12, abs=1e-12)
    assert samples[-1].temperature_k > 350.0  # it really did heat across the table


def test_without_drag_the_heat_is_the_kinetic_energy_lost():
    """With no drag, damping or external torque only friction removes kinetic energy, so at
    every instant C (T - T0) = KE(0) - KE(t); the lock conserves momentum, so the total is
    J_B J_F / (J_B + J_F) W0^2 / 2 (exact by design to rounding)."""
    _, samples = engagement(drag_nm_s=0.0)
    initial_energy_j = 0.5 * JB * W0**2
    for sample in samples[::50] + samples[-1:]:
        energy_j = 0.5 * (JB * sample.base_speed_rad_s**2 + JF * sample.follower_speed_rad_s**2)
        assert THERMAL_MASS_J_K * (sample.temperature_k - 290.0) == pytest.approx(
            initial_energy_j - energy_j, rel=1e-9, abs=1e-9)
    assert samples[-1].heat_j == pytest.approx(0.5 * JB * JF / (JB + JF) * W0**2, rel=1e-9)


def test_viscous_drag_dissipation_is_not_in_the_heat():
    """With drag the kinetic energy lost is the friction heat plus the drag dissipation: the
    clutch's thermal mass receives only |w tau_K|, as the block reference defines the power.
    The drag is backward Euler: J_B (wB' - wB) = dt (... + c w'), J_F (wF' - wF) = dt (... - c w'),
    so a step's kinetic energy change sum J (w' - w) (w' + w) / 2 has the drag part
    -c w' (w + w') / 2 dt: summed, that is the energy lost minus the heat to rounding; it
    approximates the integral of c w^2 dt to first order in dt (trapezoidal sum, rel 1e-3)."""
    plant, samples = engagement()
    dt = plant.dt_s
    steps = list(zip(samples, samples[1:], strict=False))
    scheme_drag_j = sum(DRAG_NM_S * b.slip_rad_s * 0.5 * (a.slip_rad_s + b.slip_rad_s) * dt
                        for a, b in steps)
    integral_drag_j = sum(0.5 * DRAG_NM_S * (a.slip_rad_s**2 + b.slip_rad_s**2) * dt
                          for a, b in steps)
    final = samples[-1]
    lost_j = 0.5 * JB * W0**2 - 0.5 * (JB + JF) * final.base_speed_rad_s**2
    assert integral_drag_j > 40.0  # a sizeable share of the 1333 J
    assert lost_j - final.heat_j == pytest.approx(scheme_drag_j, rel=1e-9)
    assert lost_j - final.heat_j == pytest.approx(integral_drag_j, rel=1e-3)


@pytest.mark.parametrize("factor, holds", [pytest.param(0.995, True, id="below kS(T)"),
                                           pytest.param(1.005, False, id="above kS(T)")])
def test_static_limit_after_heating_is_ks_of_the_heated_clutch(factor, holds):
    """Lock after the engagement (at T_lock ~ 354 K, kS(T_lock) ~ 0.36 vs 0.46 at the start),
    then drive the base: locked, the follower needs tau_c = J_F tau_drive / (J_B + J_F). The
    clutch unlocks iff that exceeds kS(T_lock) FN r_eff; it then slips backward (the base runs
    ahead) with the kinetic torque kK(T_lock, |w|) FN r_eff."""
    plant, samples = engagement(drag_nm_s=0.0)
    lock_k = plant.temperature_k
    assert lock_k > 350.0 and lock_k == samples[-1].temperature_k
    static_nm = static_by_hand(lock_k) * FORCE_N * RADIUS_M
    drive_nm = factor * static_nm * (JB + JF) / JF
    plant.set_inputs(Inputs(normal_force_n=FORCE_N, drive_torque_nm=drive_nm))
    assert plant.sample().clutch_torque_nm == pytest.approx(factor * static_nm, rel=1e-12)
    plant.advance(1)
    assert plant.locked is holds
    plant.advance(99)
    sample = plant.sample()
    assert sample.locked is holds
    if not holds:
        assert sample.slip_rad_s < 0.0
        assert sample.clutch_torque_nm == pytest.approx(kinetic_torque_by_hand(sample),
                                                        rel=1e-12)


@pytest.mark.parametrize("temperature_k", [295.0, 320.0, 341.5])
@pytest.mark.parametrize("factor, locks", [pytest.param(0.995, True, id="below kS(T)"),
                                           pytest.param(1.005, False, id="above kS(T)")])
def test_locking_uses_ks_at_the_current_temperature(temperature_k, factor, locks):
    """Slip 0.0005 rad/s (inside the tolerance) at temperature T: the clutch locks iff the
    constraint torque J_B tau_load / (J_B + J_F) is within kS(T) FN r_eff."""
    static_nm = static_by_hand(temperature_k) * FORCE_N * RADIUS_M
    plant = ClutchPlant(validate(friction_values(**{
        "thermal.initial_temperature": temperature_k, "initial.base_speed": 10.0,
        "initial.follower_speed": 10.0005})))
    plant.set_inputs(Inputs(normal_force_n=FORCE_N,
                            load_torque_nm=factor * static_nm * (JB + JF) / JB))
    plant.advance(1)
    assert plant.locked is locks


def test_shipped_temperature_velocity_table_through_the_plant():
    """config/friction_temperature_velocity.yaml with linear interpolation (it ships smooth):
    the torque at a few (T, |w|) states is the hand bilinear value of its own table, and the
    static limit is kS(T) of its vector. (Its table is separable, kK = a(T) + b(|w|) on every
    cell, so the cross term is tested by the non-separable table above.)"""
    params = load_params(SHIPPED, {"friction.interpolation": "linear"})
    assert params["friction.model"] == "temperature_velocity"
    temperatures = list(params["friction.temperature_vector"])
    speeds = list(params["friction.relative_velocity_vector"])
    flat = list(params["friction.kinetic_coefficient_matrix"])
    rows = [flat[k * len(speeds):(k + 1) * len(speeds)] for k in range(len(temperatures))]
    static = list(params["friction.static_coefficient_vector"])
    for temperature_k, slip in ((300.0, -150.0), (373.15, 30.0), (420.0, -199.0)):
        plant = ClutchPlant(params.replace({"thermal.initial_temperature": temperature_k,
                                            "initial.follower_speed": slip}))
        plant.set_inputs(Inputs(normal_force_n=500.0))
        sample = plant.sample()
        kinetic = kinetic_by_hand(temperature_k, abs(slip), temperatures, speeds, rows)
        expected_nm = -(1.0 if slip > 0 else -1.0) * kinetic * 500.0 * RADIUS_M
        assert sample.clutch_torque_nm == pytest.approx(expected_nm, rel=1e-12)
        # locked at that temperature: unlocks just above kS(T) FN r_eff, holds just below
        static_nm = static_by_hand(temperature_k, temperatures, static) * 500.0 * RADIUS_M
        for factor, holds in ((0.995, True), (1.005, False)):
            locked = ClutchPlant(params.replace({"thermal.initial_temperature": temperature_k,
                                                 "initial.locked": True}))
            locked.set_inputs(Inputs(normal_force_n=500.0,
                                     drive_torque_nm=factor * static_nm * (JB + JF) / JF))
            locked.advance(1)
            assert locked.locked is holds, (temperature_k, factor)
