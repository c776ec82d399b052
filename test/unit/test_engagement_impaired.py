"""The example engagement controller headless, in the triggered lockstep the fixture runs
(clutch_sim.run.headless with a controller: the states it gets impaired, its normal_force
commands through the impaired link), with config/impairments/realistic_sensors.yaml: noisy,
quantised speeds and a 2 ms command link that drops 0.1 % of the commands. Issue 25's bar:
it locks within 20 ms of its lock on exact signals, with every per-period torque change up to
the lock within the bound test_engagement_controller.py states for the exact run, and its lock
detection does not fire on noise."""

import math
from typing import NamedTuple

import numpy as np
import pytest

from clutch_sim.config.params_file import load_params
from clutch_sim.control.closed_loop import engagement_controller
from clutch_sim.control.engagement import EngagementSettings
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.run.controller_loop import ControllerInLoop
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import parse_scenario
from clutch_sim.sim_time import to_s
from support import CONFIG, TRIGGERED_LEAD_S, noisy_settings

FACTORY = "clutch_sim.control.closed_loop:engagement_controller"
REALISTIC = CONFIG / "impairments" / "realistic_sensors.yaml"
START = {"initial.base_speed": 200.0}  # the demo's: base at 200 rad/s, follower standing
DURATION_S = 0.6  # the engagement and its hold
LOCK_WITHIN_S = 0.02  # of the exact run's lock: the bar
SETTINGS = EngagementSettings()
SEED_NAMES = ("base_speed_sensor", "follower_speed_sensor", "torque_estimate", "force_link")
# Twelve seed sets besides the shipped ones: the law must not pass by a lucky draw.
SEED_SETS = [tuple(10 * k + i for i in range(1, 5)) for k in range(1, 13)]


def seeded(seeds: tuple[int, ...]) -> dict:
    return {f"impairments.{name}.seed": seed for name, seed in zip(SEED_NAMES, seeds,
                                                                    strict=True)}


class Run(NamedTuple):
    samples: list  # the plant's exact values, every tick
    holding_from_s: float  # the stamp of the first state the controller answered holding
    end_s: float  # the profile's end, on the controller's clock (0 at the first stamp)

    @property
    def lock(self) -> int:
        return [s.locked for s in self.samples].index(True)


class HoldingRecorder:
    """The example controller as it is, noting when it turns to holding."""

    def __init__(self, loop):
        self.loop, self.command_names = loop, loop.command_names
        self.holding_from_s = math.inf

    def commands(self, state) -> dict[str, float]:
        commands = self.loop.commands(state)
        if self.loop.law.law.holding and self.holding_from_s == math.inf:
            self.holding_from_s = to_s(state.stamp_ns)
        return commands


def engagement(overrides: dict, settings: dict, impaired: bool = True) -> Run:
    params = load_params(REALISTIC if impaired else None, {**START, **overrides})
    scenario = parse_scenario({"duration": DURATION_S})
    recorder = HoldingRecorder(engagement_controller(params, settings))
    samples = []
    run_scenario(params, scenario, lambda tick: samples.append(tick.sample),
                 controller=ControllerInLoop(recorder, FACTORY, params, scenario))
    return Run(samples, recorder.holding_from_s, recorder.loop.law.law.profile.end_time_s)


@pytest.fixture(scope="module")
def exact() -> Run:
    return engagement({}, {"feedforward_lead_s": TRIGGERED_LEAD_S}, impaired=False)


def jerk_bound_nm(params) -> float:
    """test_engagement_controller.py's: while slipping the torque is c F (c = kK r_eff of the
    plant) and the command moves at most R dt a period, one threshold force more where the
    friction sets in; the lock-up step is bounded the same way."""
    c_nm_n = params["friction.kinetic_coefficient"] * effective_radius_m(
        params["geometry.outer_diameter"], params["geometry.inner_diameter"],
        params["geometry.half_angle"])
    period_s = 1.0 / params["sim.publish_rate"]
    return c_nm_n * (SETTINGS.force_rate_limit_n_s * period_s
                     + params["friction.threshold_force"]) * 1.001


def check_engagement(run: Run, exact: Run, params) -> None:
    lock, samples = run.lock, run.samples
    assert abs(samples[lock].time_s - exact.samples[exact.lock].time_s) <= LOCK_WITHIN_S, (
        samples[lock].time_s, exact.samples[exact.lock].time_s)
    torque_nm = np.array([s.clutch_torque_nm for s in samples[:lock + 1]])
    assert np.abs(np.diff(torque_nm)).max() <= jerk_bound_nm(params)
    assert all(s.locked for s in samples[lock:])  # locks once and stays locked
    assert samples[-1].normal_force_n == SETTINGS.holding_force_n


def test_the_exact_run_is_the_reference_the_bar_names(exact):
    params = load_params(None, START)
    assert abs(exact.samples[exact.lock].time_s - SETTINGS.engagement_time_s) <= 0.01
    check_engagement(exact, exact, params)


@pytest.mark.parametrize("seeds", [None, *SEED_SETS], ids=lambda s: str(s or "shipped"))
def test_with_realistic_sensors_it_locks_in_time_and_as_smoothly(exact, seeds):
    overrides = seeded(seeds) if seeds else {}
    params = load_params(REALISTIC, {**START, **overrides})
    run = engagement(overrides, noisy_settings(params))
    check_engagement(run, exact, params)


def test_with_the_shipped_seeds_it_passes_with_margin(exact):
    """The shipped configuration is the one users run: within half the time window, and the
    largest torque step well within the bound."""
    params = load_params(REALISTIC, START)
    run = engagement({}, noisy_settings(params))
    lock = run.lock
    assert abs(run.samples[lock].time_s - exact.samples[exact.lock].time_s) <= (
        LOCK_WITHIN_S / 2)
    torque_nm = np.array([s.clutch_torque_nm for s in run.samples[:lock + 1]])
    assert np.abs(np.diff(torque_nm)).max() <= 0.75 * jerk_bound_nm(params)


@pytest.mark.parametrize("seeds", [None, *SEED_SETS[:4]], ids=lambda s: str(s or "shipped"))
def test_the_lock_detection_does_not_fire_on_noise(seeds):
    """Not holding before the profile's end: a noisy slip that reads 0 (both speeds
    quantised to the same step) is not a lock."""
    overrides = seeded(seeds) if seeds else {}
    params = load_params(REALISTIC, {**START, **overrides})
    run = engagement(overrides, noisy_settings(params))
    assert run.end_s <= run.holding_from_s < run.end_s + 0.0015  # the first state past it


def test_without_the_noise_setting_the_slip_test_fires_on_noise_and_locks_hard(exact):
    """What the noise setting is for: the law for exact signals under the same impairments
    holds before the profile's end, and locks with a torque step beyond the bound."""
    params = load_params(REALISTIC, START)
    run = engagement({}, {**noisy_settings(params), "slip_noise_rad_s": 0.0})
    assert run.holding_from_s < run.end_s
    torque_nm = np.array([s.clutch_torque_nm for s in run.samples[:run.lock + 1]])
    assert np.abs(np.diff(torque_nm)).max() > jerk_bound_nm(params)
