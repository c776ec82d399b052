"""Clutches with actuator models through a real node: the command topics, the refused
normal force, the state and ground-truth topics, diagnostics in the bag, the triggered
default, ros2_control positions, and a bag that re-simulates bit for bit."""

import math
import subprocess
import sys
import time

import pytest

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.analysis.review import review
from support import CONFIG

PERIOD_S = 0.001
DCT_HYDRAULIC = CONFIG / "drivelines" / "dct_hydraulic.yaml"
AREA_M2, PRELOAD_N, RATE_N_M, KISS_STROKE_M = 1e-3, 100.0, 2e4, 0.0015  # the defaults
KISS_PRESSURE_PA = (PRELOAD_N + RATE_N_M * KISS_STROKE_M) / AREA_M2  # 1.3 bar
# Valve and chamber lags far below a period, no dead time: the stroke's own lag shows alone.
FAST_HYDRAULIC = {"actuator.model": "hydraulic", "actuator.dead_time": 0.0,
                  "actuator.hydraulic.valve_time_constant": 1e-5,
                  "actuator.hydraulic.pressure_build_up_time_constant": 1e-5,
                  "initial.base_speed": 200.0}


def fill_time_s(pressure_pa: float, conductance: float = 5.0e-11) -> float:
    """x(t) = x_inf (1 - exp(-t / tau_s)) reaches the kiss stroke (warm oil's G)."""
    tau_s = AREA_M2 ** 2 / (conductance * RATE_N_M)
    x_inf = (pressure_pa * AREA_M2 - PRELOAD_N) / RATE_N_M
    return -tau_s * math.log(1.0 - KISS_STROKE_M / x_inf)


def test_a_hydraulic_clutch_fills_clamps_and_refuses_a_normal_force(clutch_plant):
    plant = clutch_plant(overrides=FAST_HYDRAULIC)  # recorded: the fixture's bag
    assert "pressure_command" in plant.command_names
    plant.publish("normal_force", 1500.0)  # the valve takes the command, not the contact
    plant.publish("pressure_command", 8.0e5)
    state = plant.step(2)  # applied from the first period's end: one period of stroke
    assert state.applied_normal_force_n == 0.0 and 0.0 < state.actuator_position_m < 1e-4
    assert state.truth_kiss_point_m == KISS_STROKE_M
    assert state.truth_kiss_pressure_pa == pytest.approx(KISS_PRESSURE_PA, rel=1e-12)
    assert state.truth_wear_m == 0.0
    state = plant.step_until(lambda s: s.applied_normal_force_n > 0.0, max_periods=200)
    # The command applies from the first period's end on.
    assert state.time_s == pytest.approx(PERIOD_S + fill_time_s(8.0e5), abs=PERIOD_S)
    assert state.actuator_position_m == KISS_STROKE_M
    state = plant.step(20)  # tau_c 10 us: the chamber has the valve's pressure
    assert state.actuator_pressure_pa == pytest.approx(8.0e5, rel=1e-9)
    assert state.applied_normal_force_n == pytest.approx(AREA_M2 * (8.0e5 - KISS_PRESSURE_PA),
                                                         rel=1e-9)
    plant.stop()
    run = load_run(plant.bag)
    assert run.rejected_commands == {"normal_force": 1}
    comparison = resimulate(run)
    assert "actuator_pressure" in comparison.deviations and comparison.largest == 0.0


def test_a_triggered_plant_with_an_actuator_advances_on_its_command(clutch_plant):
    plant = clutch_plant(overrides=FAST_HYDRAULIC, mode="triggered")
    assert plant.params["sim.trigger_topic"] == "pressure_command"
    assert plant.wait_for(lambda s: True, timeout_s=30.0).time_s == 0.0
    plant.publish("pressure_command", 8.0e5)  # the trigger: applies, then one period
    state = plant.wait_for(lambda s: s.time_s > 0.0, timeout_s=30.0)
    assert state.time_s == PERIOD_S and state.actuator_position_m > 0.0


@pytest.mark.parametrize(("arguments", "instead"), [
    (["-p", "actuator.model:=hydraulic", "-p", "sim.trigger_topic:=normal_force"],
     "pressure_command"),
    (["--params-file", str(DCT_HYDRAULIC), "-p", "sim.trigger_topic:=c2/normal_force"],
     "c2/pressure_command"),
], ids=["single", "driveline"])
def test_normal_force_cannot_trigger_a_clutch_with_an_actuator(tmp_path, arguments, instead):
    """The node refuses to start, naming the parameter and the topic to use instead."""
    result = subprocess.run(
        [sys.executable, "-m", "msg_adapters.node", "--ros-args", "-p", "sim.mode:=triggered",
         *arguments], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode != 0
    assert "sim.trigger_topic" in result.stderr and f"command {instead} instead" in result.stderr


def test_an_electromechanical_clutch_takes_its_travel_as_a_joint_position(clutch_plant):
    plant = clutch_plant(overrides={"actuator.model": "electromechanical",
                                    "actuator.dead_time": 0.0, "joints.publish_actuator": True,
                                    "initial.base_speed": 200.0})
    assert plant.params["joints.position_command_joints"] == ("clutch_actuator",)
    assert plant.params["joints.effort_command_joints"] == ()
    plant.publish_joint_commands(["clutch_actuator"], [], positions=[0.004])
    state = plant.step(200)  # 0.1 m/s: the 4 mm travel takes 40 ms, the lag settles it
    assert state.actuator_position_m == pytest.approx(0.004, abs=1e-9)
    assert state.applied_normal_force_n == pytest.approx(1100.0, rel=1e-6)  # the curve at 4 mm
    plant.stop()
    # The review reads the travel back from the recorded joint_commands message.
    figure = review(load_run(plant.bag), figure=True).figure
    (marks,) = figure.actuators
    assert marks.command_name == "position_command"
    _, held_m = figure.series.series("command")
    assert held_m[0] == 0.0 and held_m[-1] == 0.004


def test_diagnostics_report_the_actuator_phase_and_its_ground_truth(clutch_plant):
    plant = clutch_plant(overrides={**FAST_HYDRAULIC, "actuator.initial_wear": 2.0e-4})
    plant.publish("pressure_command", 8.0e5)
    plant.step(200)  # filled and clamping by 0.2 s
    time.sleep(2.5)  # /diagnostics goes out once a second of wall time, whatever the stepping
    plant.stop()
    statuses = [status for _, message in load_run(plant.bag).messages("/diagnostics")
                for status in message.status if status.name.endswith(": clutch")]
    assert statuses, "no diagnostics recorded"
    values = {pair.key: pair.value for pair in statuses[-1].values}
    assert values["actuator_phase"] == "in contact"
    assert float(values["truth.wear_m"]) == 2.0e-4
    assert float(values["truth.kiss_point_m"]) == pytest.approx(KISS_STROKE_M + 2.0e-4,
                                                                rel=1e-12)
    assert float(values["truth.kiss_pressure_pa"]) == pytest.approx(
        (PRELOAD_N + RATE_N_M * (KISS_STROKE_M + 2.0e-4)) / AREA_M2, rel=1e-12)
