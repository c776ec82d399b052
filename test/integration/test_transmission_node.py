"""A transmission (a planetary, a brake, a clutch and a halfshaft spring) through real
processes: the node publishes each spring's torque and twist as the headless run computes
them, a brake takes its own commands, faults and diagnostics like any clutch, and a recorded
run re-simulates bit for bit and reviews with its springs (the CLI and the test kit)."""

import csv
import json

import numpy as np
import pytest
import yaml
from rcl_interfaces.msg import ParameterType, ParameterValue
from rosbags.highlevel import AnyReader

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.analysis.review import review
from clutch_sim.analysis.review_plot import run_figure
from clutch_sim.config.params_file import load_params
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import parse_scenario
from msg_adapters.messages.state_messages import state_types
from support import TRANSMISSION_EXAMPLE, parameters_file_text

# Launch in the low ratio on the brake, the halfshaft shuffling, then hand over to c_high.
# The inputs start at the first period's end, where a lockstep node's first commands apply.
SHIFT_YAML = """\
duration: 0.4
inputs:
  b_low/normal_force: [[0.0, 0.0], [0.001, 3000.0], [0.2, 3000.0], [0.25, 0.0]]
  c_high/normal_force: [[0.0, 0.0], [0.2, 0.0], [0.25, 3000.0]]
  wheel/torque: {step: {height: -5.0, start_time: 0.001}}
"""
SHIFT = yaml.safe_load(SHIFT_YAML)
SHAFTS = ["sun", "ring", "carrier", "wheel"]
CLUTCH_SERVICES = tuple(f"{c}/{s}" for c in ("c_high", "b_low")
                        for s in ("trigger_fault", "reset_fault"))


@pytest.fixture
def transmission(tmp_path):
    """(parameters file, parameters, scenario file) of the transmission."""
    params_file, scenario_file = tmp_path / "transmission.yaml", tmp_path / "shift.yaml"
    params_file.write_text(parameters_file_text(TRANSMISSION_EXAMPLE))
    scenario_file.write_text(SHIFT_YAML)
    return params_file, load_params(params_file), scenario_file


@pytest.fixture
def transmission_node(lockstep_node, transmission):
    """A lockstep node of the transmission, with extra ROS args."""
    params_file, params, _ = transmission

    def start(*ros_args: str):
        return lockstep_node("--params-file", str(params_file), *ros_args,
                             state_topics=state_types(params), services=CLUTCH_SERVICES)
    return start


def headless_samples(params, duration_s: float) -> list:
    """The samples of the shift's first `duration_s`, run headless."""
    samples = []
    scenario = parse_scenario({**SHIFT, "duration": duration_s})
    run_scenario(params, scenario, lambda tick: samples.append(tick.sample))
    return samples


def test_a_spring_publishes_its_torque_and_twist_as_the_headless_run_has_them(
        transmission_node, transmission):
    """Stepped period by period, fed each period's inputs before its step, the node gives
    the headless run's states bit for bit: the shafts (ground has no joint), the brake and
    the spring's topics."""
    _, params, _ = transmission
    headless = headless_samples(params, 0.1)
    scenario = parse_scenario(SHIFT)
    controller, _ = transmission_node()
    topics = {name for name, _ in controller.node.get_topic_names_and_types()}
    assert {"/clutch/halfshaft/torque", "/clutch/halfshaft/twist",
            "/clutch/b_low/clutch_torque", "/clutch/b_low/locked"} <= topics
    defaults = command_defaults(params)
    sent = dict(defaults)
    for expected in headless[1:]:
        controller.publish_changes(scenario.inputs_at(expected.time_s, defaults), sent)
        state = controller.step()
        joints = state["joint_states"]
        assert list(joints.name) == SHAFTS
        assert list(joints.velocity) == [s.speed_rad_s for s in expected.shafts]
        assert list(joints.effort) == [s.effort_nm for s in expected.shafts]
        [spring] = expected.springs
        assert state["halfshaft/torque"].data == spring.torque_nm
        assert state["halfshaft/twist"].data == spring.twist_rad
        brake = expected.clutches[1]
        assert state["b_low/clutch_torque"].data == brake.clutch_torque_nm
        assert state["b_low/locked"].data == brake.locked
    # The brake held the ring and the halfshaft was wound up by the launch.
    assert headless[-1].clutches[1].locked and headless[-1].shafts[1].speed_rad_s == 0.0
    assert max(abs(s.springs[0].torque_nm) for s in headless) > 10.0


def spring_torque_nm(state: dict, stiffness_nm_rad: float, damping_nm_s_rad: float) -> float:
    """-(k theta + c dtheta/dt) from the published twist and joint speeds (carrier -> wheel)."""
    speeds = dict(zip(state["joint_states"].name, state["joint_states"].velocity, strict=True))
    rate_rad_s = speeds["wheel"] - speeds["carrier"]
    return -(stiffness_nm_rad * state["halfshaft/twist"].data + damping_nm_s_rad * rate_rad_s)


def test_a_spring_and_a_road_load_change_live_and_what_they_join_does_not(transmission_node):
    """The halfshaft's stiffness and damping and the wheel's quadratic drag are live ROS
    parameters: the published spring torque follows -(k theta + c dtheta/dt) with the new
    values from the next period; what the spring joins is read-only."""
    controller, _ = transmission_node()
    controller.publish("b_low/normal_force", 3000.0)  # launch in low: the halfshaft winds up
    state = controller.step(50)
    assert state["halfshaft/torque"].data == pytest.approx(
        spring_torque_nm(state, 8000.0, 5.0), rel=1e-12, abs=1e-9)
    for name, value in (("springs.halfshaft.stiffness", 12000.0),
                        ("springs.halfshaft.damping", 2.0),
                        ("shafts.wheel.quadratic_drag", 0.5)):
        result = controller.set_parameter(name, ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        assert result.successful, result.reason
    state = controller.step(20)
    assert state["halfshaft/torque"].data == pytest.approx(
        spring_torque_nm(state, 12000.0, 2.0), rel=1e-12, abs=1e-9)
    assert abs(state["halfshaft/torque"].data - spring_torque_nm(state, 8000.0, 5.0)) > 1.0
    fixed = controller.set_parameter("springs.halfshaft.base", ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value="sun"))
    assert not fixed.successful and "read-only" in fixed.reason


def test_a_brake_takes_its_joint_command_fault_and_reset_and_has_its_diagnostics(
        transmission_node):
    controller, _ = transmission_node("-p", "faults.enabled:=true", "-p",
                                      "faults.trigger:=external")
    controller.publish_joint_commands(["c_high", "b_low"], [0.0, 2000.0])
    state = controller.step()
    assert state["b_low/applied_normal_force"].data == 2000.0
    assert state["c_high/applied_normal_force"].data == 0.0
    assert controller.call("b_low/trigger_fault").success
    state = controller.step()
    assert (state["c_high/faulted"].data, state["b_low/faulted"].data) == (False, True)
    assert controller.call("b_low/reset_fault").success
    assert not controller.step()["b_low/faulted"].data

    def brake_in_diagnostics():
        return any(status.name == "/clutch/clutch_sim: clutch b_low"
                   for message in controller.diagnostics for status in message.status)
    controller.spin_until(brake_in_diagnostics, 5.0, "diagnostics of the brake b_low")


def test_a_recorded_transmission_resimulates_bit_for_bit_and_reviews_its_springs(
        cli, transmission, tmp_path):
    params_file, _, scenario_file = transmission
    bag, table = tmp_path / "bag", tmp_path / "run.csv"
    result = cli("simulate", "--params", str(params_file), "--scenario", str(scenario_file),
                 "--record", str(bag), "--csv", str(table))
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(table.open()))
    torque_nm = np.array([float(row["halfshaft.torque"]) for row in rows])
    twist_rad = np.array([float(row["halfshaft.twist"]) for row in rows])
    # An independent reader finds the spring's topics in the bag, as the CSV has them.
    with AnyReader([bag]) as reader:
        [connection] = [c for c in reader.connections if c.topic == "/clutch/halfshaft/torque"]
        recorded = [reader.deserialize(raw, connection.msgtype).data
                    for _, _, raw in reader.messages([connection])]
    assert recorded == list(torque_nm)
    resimulated = cli("resimulate", str(bag))
    assert resimulated.returncode == 0, resimulated.stdout + resimulated.stderr
    assert "bit-identical" in resimulated.stdout
    assert "halfshaft/torque" in resimulated.stdout and "halfshaft/twist" in resimulated.stdout
    summary = json.loads(cli("review", str(bag), "--json").stdout)["springs"]["halfshaft"]
    assert summary == {"peak_torque_nm": max(abs(torque_nm)),
                       "min_twist_rad": min(twist_rad), "max_twist_rad": max(twist_rad)}
    plot = tmp_path / "review.png"
    assert cli("review", str(bag), "--plot", str(plot)).returncode == 0
    assert plot.read_bytes()[:4] == b"\x89PNG"
    # The figure's spring panel holds the recorded extremes (the decimation keeps them).
    figure = run_figure([review(load_run(bag), figure=True).figure], "bag")
    [panel] = [axis for axis in figure.axes if axis.get_ylabel() == "spring torque [N m]"]
    [line] = panel.get_lines()
    assert line.get_label() == "halfshaft torque"
    assert (min(line.get_ydata()), max(line.get_ydata())) == (min(torque_nm), max(torque_nm))


def test_the_test_kit_reads_springs_by_name_and_its_bag_resimulates(clutch_plant,
                                                                   transmission):
    params_file, params, _ = transmission
    headless = headless_samples(params, 0.03)
    plant = clutch_plant(params_file)
    plant.publish("b_low/normal_force", 3000.0)
    plant.publish("wheel/torque", -5.0)
    for _ in range(30):  # one period a step: each published, no parameter changed
        state = plant.step()
    expected = headless[-1]
    assert set(state.springs) == {"halfshaft"}
    assert state.springs["halfshaft"].torque_nm == expected.springs[0].torque_nm
    assert state.springs["halfshaft"].twist_rad == expected.springs[0].twist_rad
    assert state.clutches["b_low"].locked and state.shafts["ring"].speed_rad_s == 0.0
    history = plant.history()
    assert list(history.springs["halfshaft"].torque_nm) == [
        s.springs[0].torque_nm for s in headless[1:]]
    assert list(history.springs["halfshaft"].twist_rad) == [
        s.springs[0].twist_rad for s in headless[1:]]
    assert plant.stop() == 0
    comparison = resimulate(load_run(plant.bag))
    assert comparison.largest == 0.0 and comparison.ticks == 31
    assert {"halfshaft/torque", "halfshaft/twist"} <= set(comparison.deviations)
