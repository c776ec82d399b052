"""A driveline through a real node process, as a controller talks to it: per-clutch topics
and services, a lockstep run equal to the headless one, and the graph fixed while running."""

import math

import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue

from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import parse_scenario
from msg_adapters.messages.state_messages import state_types
from support import CONFIG

DCT = str(CONFIG / "drivelines/dct.yaml")
DCT_PARAMS = load_params(DCT)
CLUTCH_SERVICES = tuple(f"{c}/{s}" for c in ("c1", "c2") for s in ("trigger_fault",
                                                                    "reset_fault"))


@pytest.fixture
def dct_node(lockstep_node):
    """A lockstep node running the shipped DCT, with extra ROS args."""
    def start(*ros_args: str):
        return lockstep_node("--params-file", DCT, *ros_args,
                             state_topics=state_types(DCT_PARAMS), services=CLUTCH_SERVICES)
    return start


def test_each_clutchs_command_reaches_that_clutch_only(dct_node):
    controller, _ = dct_node()
    controller.publish("c1/normal_force", 800.0)
    state = controller.step()
    assert state["c1/applied_normal_force"].data == 800.0
    assert state["c2/applied_normal_force"].data == 0.0
    controller.publish("c2/normal_force", 600.0)
    state = controller.step()
    assert (state["c1/applied_normal_force"].data, state["c2/applied_normal_force"].data) == (
        800.0, 600.0)
    joints = state["joint_states"]
    assert list(joints.name) == ["engine", "odd", "even", "output"]
    topics = {name for name, _ in controller.node.get_topic_names_and_types()}
    assert "/clutch/c1/clutch_torque" in topics
    assert not topics & {"/clutch/clutch_torque", "/clutch/normal_force", "/clutch/locked"}


def test_a_dct_handover_in_lockstep_equals_the_headless_run(dct_node):
    """Launch on c1, hand the engine torque over to c2: the node stepped period by period,
    fed the inputs of each period before its step, gives the headless run's states bit for
    bit."""
    scenario = parse_scenario({"duration": 0.25, "inputs": {
        "c1/normal_force": [[0.0, 0.0], [0.019, 0.0], [0.02, 2500.0], [0.119, 2500.0],
                            [0.12, 0.0]],
        "c2/normal_force": [[0.0, 0.0], [0.099, 0.0], [0.1, 3000.0]],
        "engine/torque": {"step": {"height": 120.0, "start_time": 0.01}},
        "output/torque": {"step": {"height": -30.0, "start_time": 0.02}}}})
    headless = []
    run_scenario(DCT_PARAMS, scenario, lambda tick: headless.append(tick.sample))
    controller, _ = dct_node()
    defaults = {"c1/normal_force": 0.0, "c1/shift_force": 0.0, "c2/normal_force": 0.0,
                "c2/shift_force": 0.0, "engine/torque": 0.0, "odd/torque": 0.0,
                "even/torque": 0.0, "output/torque": 0.0}
    sent = dict(defaults)
    for expected in headless[1:]:
        controller.publish_changes(scenario.inputs_at(expected.time_s, defaults), sent)
        state = controller.step()
        joints = state["joint_states"]
        assert list(joints.position) == [s.angle_rad for s in expected.shafts]
        assert list(joints.velocity) == [s.speed_rad_s for s in expected.shafts]
        assert list(joints.effort) == [s.effort_nm for s in expected.shafts]
        for name, clutch in zip(("c1", "c2"), expected.clutches, strict=True):
            assert state[f"{name}/clutch_torque"].data == clutch.clutch_torque_nm
            assert state[f"{name}/locked"].data == clutch.locked
    # The handover happened: c1 locked first, c2 holds at the end with c1 open.
    assert any(sample.clutches[0].locked for sample in headless)
    assert headless[-1].clutches[1].locked and not headless[-1].clutches[0].locked


def test_each_clutch_takes_its_own_fault_and_reset(dct_node):
    controller, _ = dct_node("-p", "faults.enabled:=true", "-p", "faults.trigger:=external")
    assert controller.call("c2/trigger_fault").success
    state = controller.step()
    assert (state["c1/faulted"].data, state["c2/faulted"].data) == (False, True)
    refused = controller.call("c2/trigger_fault")
    assert not refused.success and "already active" in refused.message
    assert controller.call("trigger_fault").success  # every clutch whose fault is enabled
    state = controller.step()
    assert (state["c1/faulted"].data, state["c2/faulted"].data) == (True, True)
    assert controller.call("c1/reset_fault").success
    state = controller.step()
    assert (state["c1/faulted"].data, state["c2/faulted"].data) == (False, True)
    def c2_faulted_in_diagnostics():
        return any(status.name.endswith("clutch c2") and status.message == "faulted"
                   for message in controller.diagnostics[-1:] for status in message.status)
    controller.diagnostics.clear()
    controller.spin_until(c2_faulted_in_diagnostics, 5.0, "diagnostics of clutch c2")


def test_the_graph_is_read_only_and_a_clutch_value_changes_live(dct_node):
    controller, _ = dct_node()
    ratio = controller.set_parameter("gears.g1.ratio", ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=3.0))
    assert not ratio.successful and "read-only" in ratio.reason
    replaced = controller.set_parameter("plant.base_inertia", ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=0.5))
    assert not replaced.successful and "not used with a driveline" in replaced.reason
    # c2 sets no friction value of its own in the file: it can still be given one live.
    controller.publish("c2/normal_force", 1000.0)
    before = abs(controller.step()["c2/clutch_torque"].data)
    changed = controller.set_parameter("clutches.c2.friction.kinetic_coefficient",
                                       ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                      double_value=0.2))
    assert changed.successful, changed.reason
    controller.step()
    after = abs(controller.step()["c2/clutch_torque"].data)
    assert after == pytest.approx(before * 0.2 / 0.30, rel=1e-12)
    assert math.isfinite(after)
