"""Order of accuracy: halving the step halves the error of a slipping case (first order).

Case: fixed friction, constant normal force, slipping throughout with the base ahead (w < 0),
follower damping b, no load. The clutch torque on the follower is then the constant
tau_K = kK FN r_eff, and
    J_F dwF/dt = tau_K - b wF  =>  wF(t) = tau_K / b + (wF0 - tau_K / b) exp(-b t / J_F).
The plant treats the damping implicitly (backward Euler): wF' = (wF + dt tau_K / J_F) /
(1 + dt b / J_F), i.e. wF_n - wF_inf = (wF0 - wF_inf) (1 + lambda dt)^-n with lambda = b / J_F.
Its error at t = n dt is (wF0 - wF_inf) e^{-lambda t} lambda^2 t dt / 2 + O(dt^2): not zero,
and first order, so each halving of dt should halve it (ratio -> 2).
The base (J_B large) only has to stay ahead: it slows by tau_K / J_B * t = 0.7 rad/s.
"""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import ClutchPlant, Inputs

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
KK, FORCE_N = 0.30, 200.0
JB, JF, B_F = 10.0, 0.2, 0.5  # kg m^2, kg m^2, N m s/rad
WB0, WF0 = 300.0, 0.0  # rad/s
DURATION_S = 0.4  # one time constant J_F / b
STEP_RATES_HZ = (1000.0, 2000.0, 4000.0, 8000.0)


def follower_speed_exact(t_s: float) -> float:
    tau_k = KK * FORCE_N * RADIUS_M
    final = tau_k / B_F
    return final + (WF0 - final) * math.exp(-B_F * t_s / JF)


def follower_speed_error(step_rate_hz: float) -> float:
    """wF(plant) - wF(exact) at DURATION_S, checking the case slips with tau_K throughout."""
    params = validate({
        "friction.model": "fixed", "friction.kinetic_coefficient": KK,
        "plant.base_inertia": JB, "plant.follower_inertia": JF, "plant.follower_damping": B_F,
        "initial.base_speed": WB0, "initial.follower_speed": WF0,
        "sim.step_rate": step_rate_hz, "sim.publish_rate": 1000.0})
    plant = ClutchPlant(params)
    plant.set_inputs(Inputs(normal_force_n=FORCE_N))
    steps_per_period = round(step_rate_hz / 1000.0)
    for _ in range(round(DURATION_S * 1000.0)):
        plant.advance(steps_per_period)
        sample = plant.sample()
        assert not sample.locked and sample.slip_rad_s < -100.0
        assert sample.clutch_torque_nm == pytest.approx(KK * FORCE_N * RADIUS_M, rel=1e-12)
    assert plant.time_s == pytest.approx(DURATION_S, abs=1e-12)
    return plant.follower_speed_rad_s - follower_speed_exact(DURATION_S)


def test_halving_the_step_halves_the_follower_speed_error():
    errors = [follower_speed_error(rate) for rate in STEP_RATES_HZ]
    # leading term (wF0 - wF_inf) e^{-lambda t} lambda^2 t dt / 2 at 1 kHz: about 0.017 rad/s
    lam = B_F / JF
    wf_inf = KK * FORCE_N * RADIUS_M / B_F
    predicted = [(WF0 - wf_inf) * math.exp(-lam * DURATION_S) * lam**2 * DURATION_S
                 / (2.0 * rate) for rate in STEP_RATES_HZ]
    for error, leading in zip(errors, predicted, strict=True):
        assert error == pytest.approx(leading, rel=0.01)  # the error is the scheme's, not ~0
        assert abs(error) > 1e-4
    ratios = [coarse / fine for coarse, fine in zip(errors, errors[1:], strict=False)]
    for ratio in ratios:
        assert 1.8 < ratio < 2.2, ratios
