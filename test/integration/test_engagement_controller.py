"""The engagement controller node (`clutch-sim-controller`) closing the loop with a realtime
plant node, each its own process, through real topics. The plant records the run: its bag
holds every command it applied and every state, where a Python subscriber at 1 kHz could miss
some."""

import signal
import sys

import numpy as np
import pytest
from std_msgs.msg import Float64

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.config.params_file import load_params
from clutch_sim.control.engagement import EngagementSettings
from clutch_sim.model.geometry import effective_radius_m
from node_harness import Controller
from support import CONFIG, ChildProcess, NodeProcess, noisy_settings, unique_domain_id

pytestmark = pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark

SETTINGS = EngagementSettings()
REALISTIC = CONFIG / "impairments" / "realistic_sensors.yaml"
# Realtime on a loaded machine: a late state or command holds the force a little longer, so
# the lock may come later than the profile's end; four engagement times is generous.
LOCK_WITHIN_S = 4 * SETTINGS.engagement_time_s
COMMON_SPEED_RAD_S = 0.1 * 200.0 / (0.1 + 0.2)  # J_B w0 / (J_B + J_F): momentum conserved


def controller_command(*ros_args: str) -> list[str]:
    return [sys.executable, "-m", "msg_adapters.engagement_controller", "--ros-args",
            *ros_args]


def test_the_controller_locks_a_realtime_plant_from_the_demo_start(tmp_path):
    domain_id, bag = unique_domain_id(), tmp_path / "run"
    plant = NodeProcess(domain_id, ["-r", "__ns:=/clutch", "-p", "initial.base_speed:=200.0",
                                    "-p", "initial.follower_speed:=0.0", "-p",
                                    "record.enabled:=true", "-p", f"record.path:={bag}"])
    observer = controller = None
    try:
        observer = Controller(domain_id, state_topics={"applied_normal_force": Float64})
        observer.wait_ready(plant)
        controller = ChildProcess(controller_command("-r", "__ns:=/clutch"), domain_id)
        applied = observer.received["applied_normal_force"]

        def holding() -> bool:  # the controller has seen the lock and ramped to hold it
            if controller.process.poll() is not None:
                raise RuntimeError("controller exited: " + controller.output()[1])
            return bool(applied) and applied[-1].data == SETTINGS.holding_force_n

        observer.spin_until(holding, 60.0, "the holding force")
        code, _ = controller.stop(signal.SIGINT)
        _, stderr = controller.output()
        assert code == 0 and "Traceback" not in stderr, stderr
        assert "holding from " in stderr  # the lock, as the controller saw it
        assert plant.stop()[0] == 0
    finally:
        if controller is not None:
            controller.stop(timeout_s=5.0)
        if observer is not None:
            observer.close()
        plant.stop(timeout_s=5.0)
    run = load_run(bag)
    forces_n = [value for tick in run.ticks for name, value in tick.commands
                if name == "normal_force"]
    assert forces_n and all(0.0 <= f <= SETTINGS.max_normal_force_n for f in forces_n)
    samples = run.samples()
    # The plant stood at 200 rad/s of slip until the controller's first command took hold.
    started = next(s for s in samples if abs(s.slip_rad_s) < 200.0)
    lock = next(i for i, s in enumerate(samples) if s.locked)
    assert samples[lock].time_s - started.time_s <= LOCK_WITHIN_S
    assert all(s.locked for s in samples[lock:])
    assert samples[-1].base_speed_rad_s == pytest.approx(COMMON_SPEED_RAD_S, rel=1e-9)


TRIGGERED_PERIODS = 600  # 0.6 s: the 0.3 s engagement and its hold


def _triggered_engagement(clutch_plant, params_file=None, *settings: str) -> list:
    """The controller in the loop of a triggered plant, as a controller team would run it:
    the fixture starts both, the controller's commands drive time. Every period as the
    plant recorded it, its exact values (a subscriber beside a loop this fast may miss some
    on a loaded machine; the bag has them all). `settings`: the controller's -p arguments
    (default: the triggered lead)."""
    settings = settings or ("feedforward_lead_s:=0.0005",)
    arguments = [argument for setting in settings for argument in ("-p", setting)]
    plant = clutch_plant(params_file, overrides={"initial.base_speed": 200.0},
                         mode="triggered",
                         controller=controller_command("-r", "__ns:=/clutch", *arguments))
    plant.wait_for(lambda state: state.time_s >= TRIGGERED_PERIODS * 1e-3, timeout_s=60.0)
    plant.stop()
    return load_run(plant.bag).samples()[:TRIGGERED_PERIODS + 1]


def test_the_controller_engages_smoothly_and_repeats_bit_for_bit_triggered(clutch_plant):
    first, second = _triggered_engagement(clutch_plant), _triggered_engagement(clutch_plant)
    assert first == second  # every output of every period, float for float
    assert [round(s.time_s * 1e3) for s in first] == list(range(TRIGGERED_PERIODS + 1))
    locked = [s.locked for s in first]
    lock = locked.index(True)
    assert all(locked[lock:])  # locks once and stays locked
    # Within the profile's 0.3 s, give or take its last hundredth (the quintic's slip is
    # 1e-5 of the start 10 ms before its end): the loop tracks it closely when nothing stalls.
    assert abs(first[lock].time_s - SETTINGS.engagement_time_s) <= 0.01
    # Jerk: while slipping the torque is c F (c = kK r_eff), and the command moves at most
    # R dt per period; one threshold force more where the friction sets in. The lock-up
    # step is bounded the same way: the profile's torque has gone to zero there.
    c_nm_n = 0.3 * effective_radius_m(0.150, 0.100, 12.0)
    bound_nm = c_nm_n * (SETTINGS.force_rate_limit_n_s * 1e-3 + 1.0) * 1.001
    torque = np.array([s.clutch_torque_nm for s in first])
    assert np.abs(np.diff(torque[:lock + 1])).max() <= bound_nm
    assert first[lock].base_speed_rad_s == pytest.approx(COMMON_SPEED_RAD_S, rel=1e-9)


def _lock_up(samples) -> tuple[float, float]:
    """(the lock time, the largest torque change per period up to and including it), the
    clutch locked from then on."""
    locked = [s.locked for s in samples]
    lock = locked.index(True)
    assert all(locked[lock:])
    torque = np.array([s.clutch_torque_nm for s in samples[:lock + 1]])
    return samples[lock].time_s, np.abs(np.diff(torque)).max()


def test_with_realistic_sensors_the_controller_locks_on_time_and_smoothly_triggered(
        clutch_plant):
    """Issue 25's bar: with config/impairments/realistic_sensors.yaml (noisy, quantised
    speeds; a 2 ms link dropping 0.1 % of the commands) the controller, told its slip noise
    and the link's delay (test_engagement_impaired.py: noisy_settings), locks within 20 ms of
    its lock on exact signals, within the same jerk bound: its lock detection does not fire
    on noise. The plant's exact values come from its bag."""
    exact_lock_s, _ = _lock_up(_triggered_engagement(clutch_plant))
    params = load_params(REALISTIC, {"initial.base_speed": 200.0})
    told = noisy_settings(params)
    lock_s, step_nm = _lock_up(_triggered_engagement(
        clutch_plant, REALISTIC, *(f"{name}:={value!r}" for name, value in told.items())))
    assert abs(lock_s - exact_lock_s) <= 0.02
    c_nm_n = 0.3 * effective_radius_m(0.150, 0.100, 12.0)
    assert step_nm <= c_nm_n * (SETTINGS.force_rate_limit_n_s * 1e-3 + 1.0) * 1.001
