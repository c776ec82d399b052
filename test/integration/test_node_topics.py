"""The node as its own process, driven only through topics and services like a controller."""

import json
import math
import signal
import sys
import time

import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from clutch_sim.model.geometry import effective_radius_m
from node_harness import sim_time, speeds
from support import ROOT, ChildProcess, NodeProcess, unique_domain_id

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
PERIOD_S = 0.001


def test_engagement_locks_at_the_closed_form_time_and_speed(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.base_speed:=200.0")
    controller.publish("normal_force", 1500.0)
    state = controller.step()
    assert state["applied_normal_force"].data == 1500.0
    assert state["engaged"].data and not state["locked"].data
    # Joint efforts: the clutch torque on each shaft, kK FN r_eff, the base braked.
    kinetic_nm = 0.3 * 1500.0 * RADIUS_M
    assert state["joint_states"].effort.tolist() == pytest.approx([-kinetic_nm, kinetic_nm])
    assert state["clutch_torque"].data == pytest.approx(kinetic_nm)
    lock_time = None
    for _ in range(200):
        state = controller.step()
        if state["locked"].data:
            lock_time = sim_time(state)
            break
    # Force applied from t = 1 ms; |w| falls at kK FN r (1/JB + 1/JF).
    expected = PERIOD_S + 200.0 / (kinetic_nm * (1 / 0.1 + 1 / 0.2))
    assert lock_time == pytest.approx(expected, abs=PERIOD_S)
    base, follower = speeds(state)
    assert base == follower == pytest.approx(200.0 * 0.1 / 0.3, rel=1e-12)
    assert state["temperature"].temperature == pytest.approx(
        300.0 - 273.15 + 0.5 * (0.1 * 0.2 / 0.3) * 200.0**2 / 50.0, rel=1e-9)
    assert state["power"].data == 0.0 and state["slip"].data == 0.0


def test_state_headers_joint_names_and_clock_are_those_of_the_tick(lockstep_node):
    """The node publishes CDR it encodes itself: every header field must arrive, and /clock
    (sim.publish_clock) must carry the states' stamp."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    controller, _ = lockstep_node("-p", "sim.publish_clock:=true", "-p",
                                  "joints.base_name:=crank")
    clocks = []
    controller.node.create_subscription(
        Clock, "/clock", clocks.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    controller.spin_until(lambda: controller.node.count_publishers("/clock") > 0, 20.0,
                          "the /clock publisher")
    state = controller.step(3)
    controller.spin_until(lambda: clocks and clocks[-1].clock == state["joint_states"].header.stamp,
                          10.0, "the /clock of the last step")
    joints, temperature = state["joint_states"], state["temperature"]
    assert joints.name == ["crank", "follower_shaft"] and joints.header.frame_id == ""
    assert temperature.header.frame_id == "clutch_sim" and temperature.variance == 0.0
    assert (joints.header.stamp.sec, joints.header.stamp.nanosec) == (0, 3_000_000)
    assert temperature.header.stamp == joints.header.stamp


def test_drive_torque_above_the_static_limit_unlocks(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.locked:=true")
    controller.publish("normal_force", 500.0)
    static_nm = 0.35 * 500.0 * RADIUS_M
    # Locked, tau_c = JF tau_drive / (JB + JF): just below and just above the limit.
    controller.publish("drive_torque", 0.99 * static_nm * 1.5)
    assert controller.step(5)["locked"].data
    controller.publish("drive_torque", 1.01 * static_nm * 1.5)
    controller.step()  # applied from this instant on
    state = controller.step(2)
    assert not state["locked"].data and state["slip"].data < 0.0
    assert state["clutch_torque"].data == pytest.approx(0.3 * 500.0 * RADIUS_M)


def test_trigger_fault_cannot_transmit_power(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.locked:=true", "-p", "faults.enabled:=true",
                                  "-p", "faults.trigger:=external")
    controller.publish("normal_force", 500.0)
    controller.publish("drive_torque", 10.0)
    assert controller.step(3)["locked"].data
    response = controller.call("trigger_fault")
    assert response.success, response.message
    state = controller.step()
    assert state["faulted"].data and not state["engaged"].data
    state = controller.step()
    assert not state["locked"].data and state["clutch_torque"].data == 0.0
    assert not controller.call("trigger_fault").success  # already active
    assert controller.call("reset_fault").success
    controller.step()
    assert not controller.step(2)["faulted"].data


def test_trigger_fault_cannot_unlock_and_reset(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.locked:=true", "-p", "faults.enabled:=true",
                                  "-p", "faults.behavior:=cannot_unlock", "-p",
                                  "faults.trigger:=external", "-p", "initial.base_speed:=5.0",
                                  "-p", "initial.follower_speed:=5.0")
    controller.publish("normal_force", 500.0)
    controller.step(2)
    assert controller.call("trigger_fault").success
    controller.publish("normal_force", 0.0)
    controller.publish("drive_torque", 50.0)
    state = controller.step(50)
    assert state["locked"].data and state["faulted"].data
    base, follower = speeds(state)
    assert base == follower > 5.0
    before = sim_time(state)
    state = controller.reset()
    assert sim_time(state) == pytest.approx(before + PERIOD_S)  # time goes on
    assert speeds(state) == (5.0, 5.0)
    assert not state["faulted"].data and state["locked"].data
    state = controller.step(3)  # no fault: without force the clutch releases
    assert not state["locked"].data


def test_trigger_fault_is_refused_when_faults_are_disabled(lockstep_node):
    controller, _ = lockstep_node()
    response = controller.call("trigger_fault")
    assert not response.success and "faults.enabled" in response.message


def test_lockstep_runs_are_bit_identical(lockstep_node):
    def run() -> list:
        controller, _ = lockstep_node("-p", "initial.base_speed:=150.0")
        trace = []
        for step in range(120):
            if step % 10 == 0:
                controller.publish("normal_force", 20.0 * step)
            if step == 60:
                controller.publish("drive_torque", 30.0)
            state = controller.step()
            trace.append((sim_time(state), *speeds(state), state["clutch_torque"].data,
                          state["temperature"].temperature, state["locked"].data))
        return trace

    first, second = run(), run()
    assert first == second
    assert any(row[-1] for row in first)  # the run did lock, so the trace is not trivial


def test_step_answers_with_the_new_simulated_time(lockstep_node):
    controller, _ = lockstep_node()
    assert [controller.call("step").message for _ in range(3)] == ["0.001", "0.002", "0.003"]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_commands_are_rejected_and_reported(lockstep_node, bad):
    controller, _ = lockstep_node("-p", "initial.base_speed:=100.0")
    controller.publish("normal_force", 300.0)
    controller.step()
    controller.publish("normal_force", bad)
    controller.publish("drive_torque", bad)
    state = controller.step()
    assert state["applied_normal_force"].data == 300.0  # the last good value stays
    values = [state[t].data for t in ("clutch_torque", "slip", "power")]
    assert all(math.isfinite(v) for v in values)

    def warned():
        for array in controller.diagnostics:
            for status in array.status:
                pairs = {kv.key: kv.value for kv in status.values}
                if (status.name.endswith("inputs") and status.level == b"\x01"
                        and pairs.get("rejected.normal_force") == "1"
                        and pairs.get("rejected.drive_torque") == "1"):
                    return True
        return False

    controller.spin_until(warned, 10.0, "a WARN diagnostic counting the rejected commands")


def test_negative_normal_force_reads_as_zero(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.base_speed:=100.0")
    controller.publish("normal_force", -400.0)
    state = controller.step(5)
    assert state["applied_normal_force"].data == 0.0 and not state["engaged"].data
    assert speeds(state) == (100.0, 0.0)


def test_command_timeout_falls_back_to_zero_force(lockstep_node):
    controller, _ = lockstep_node("-p", "sim.command_timeout:=0.05", "-p",
                                  "initial.base_speed:=100.0", "-p", "plant.load_torque:=2.0")
    controller.publish("normal_force", 50.0)
    controller.publish("load_torque", 7.0)
    state = controller.step(40)
    assert state["applied_normal_force"].data == 50.0
    state = controller.step(20)  # 60 ms without a new command
    assert state["applied_normal_force"].data == 0.0

    def timed_out():
        return any(s.name.endswith("inputs") and "timed out" in s.message
                   and "normal_force" in s.message and "load_torque" in s.message
                   for a in controller.diagnostics for s in a.status)

    controller.spin_until(timed_out, 10.0, "diagnostics reporting the timeout")
    controller.publish("normal_force", 50.0)
    assert controller.step()["applied_normal_force"].data == 50.0


def test_a_parameter_change_that_breaks_a_rule_is_refused_with_the_start_up_text(
        lockstep_node, tmp_path):
    controller, _ = lockstep_node("-p", "initial.base_speed:=100.0")
    result = controller.set_parameter(
        "geometry.inner_diameter",
        ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.2))
    assert not result.successful
    expected = ("parameter 'geometry.inner_diameter' = 0.2: must be less than "
                "geometry.outer_diameter (0.15)")
    assert result.reason == expected
    assert controller.get_parameter("geometry.inner_diameter").double_value == 0.1
    controller.publish("normal_force", 100.0)
    state = controller.step()
    assert state["clutch_torque"].data == pytest.approx(0.3 * 100.0 * RADIUS_M)
    # The same value at start: the same text, a non-zero exit and no traceback.
    process = NodeProcess(unique_domain_id(), ["-p", "geometry.inner_diameter:=0.2"])
    code = process.process.wait(timeout=30)
    _, stderr = process.output()
    assert code == 2 and expected in stderr and "Traceback" not in stderr


def test_a_live_parameter_change_takes_effect_at_the_next_step(lockstep_node):
    controller, _ = lockstep_node("-p", "initial.base_speed:=100.0")
    controller.publish("normal_force", 100.0)
    controller.step()
    result = controller.set_parameter(
        "friction.kinetic_coefficient",
        ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.2))
    assert result.successful, result.reason
    assert controller.step()["clutch_torque"].data == pytest.approx(0.2 * 100.0 * RADIUS_M)


def test_namespace_and_topic_remapping(lockstep_node):
    controller, _ = lockstep_node("-r", "normal_force:=shift_cmd/force", namespace="/rig7")
    assert controller.service_prefix == "/rig7/clutch_sim"
    controller.publish("normal_force", 250.0, topic="/rig7/shift_cmd/force")
    assert controller.step()["applied_normal_force"].data == 250.0


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signals_stop_the_node_cleanly_within_a_second(lockstep_node, sig):
    for mode in ("realtime", "lockstep"):
        _, process = lockstep_node(mode=mode)
        code, seconds = process.stop(sig)
        assert code == 0 and seconds < 1.0, (mode, code, seconds)


@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
def test_realtime_mode_keeps_simulated_time_with_wall_time(lockstep_node):
    """Each joint state arrives some lag after its stamp: the smallest (arrival - stamp) of
    a stretch of messages is the offset of the wall and simulated clocks, whatever backlog
    a loaded machine leaves the subscriber in. A node that keeps pace keeps that offset,
    give or take what the machine took from every process meanwhile (the stall probe's lost
    time over the same seconds) and what the node itself reports it fell behind wall time
    when it got too little CPU (diagnostics): it may lag, but never silently."""
    controller, _ = lockstep_node(mode="realtime")
    # Only joint_states (and /diagnostics): a Python controller taking all ten state topics
    # at 1 kHz falls behind on a loaded machine.
    for subscription in list(controller.node.subscriptions):
        if not subscription.topic_name.endswith(("/joint_states", "/diagnostics")):
            controller.node.destroy_subscription(subscription)
    arrivals = []  # (wall s, simulated s) of each joint state as it arrives
    controller.node.create_subscription(
        JointState, "/clutch/joint_states",
        lambda m: arrivals.append((time.monotonic(), sim_time({"joint_states": m}))),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    controller.spin_until(lambda: arrivals, 20.0, "realtime state")
    probe = ChildProcess([sys.executable, str(ROOT / "bench" / "stall_probe.py"), "--rate",
                          "1000", "--duration", "3", "--warmup", "0", "--fifo-prio", "0"])
    start_s = arrivals[-1][0]
    controller.diagnostics.clear()  # from the window's start on
    controller.spin_until(lambda: arrivals[-1][0] - start_s > 3.0, 20.0, "3 s of state")
    assert probe.finish(timeout_s=20.0) == 0, probe.stderr
    machine_took_s = json.loads(probe.stdout.strip().splitlines()[-1])["overruns"] * 1e-3
    seen = len(controller.diagnostics)
    controller.spin_until(lambda: len(controller.diagnostics) > seen, 5.0,
                          "diagnostics after the window")
    reported_behind_s = 1e-3 * max(
        float(value.value) for message in controller.diagnostics for status in message.status
        if status.name.endswith(": loop") for value in status.values
        if value.key == "behind_wall_time_ms")

    def clock_offset_s(stretch) -> float:
        return min(wall - simulated for wall, simulated in stretch)

    window = [a for a in arrivals if a[0] >= start_s]
    first = [a for a in window if a[0] < start_s + 0.5]
    last = [a for a in window if a[0] > window[-1][0] - 0.5]
    assert last[-1][1] - first[0][1] > 2.5  # simulated time ran
    drift_s = clock_offset_s(last) - clock_offset_s(first)
    assert abs(drift_s) <= 0.1 + machine_took_s + reported_behind_s, (
        drift_s, machine_took_s, reported_behind_s)
    assert not controller.call("step").success  # ~/step belongs to lockstep


def test_a_realtime_node_that_cannot_keep_up_still_serves_commands_and_services(
        lockstep_node):
    # 100 steps per 0.1 ms period take a few hundred us: every tick is late, so the loop
    # never has time left before a deadline; it must still serve the executor now and then.
    controller, process = lockstep_node("-p", "sim.publish_rate:=10000.0", "-p",
                                        "sim.step_rate:=1000000.0", mode="realtime")
    applied = controller.received["applied_normal_force"]
    controller.publish("normal_force", 123.0)
    controller.spin_until(lambda: applied and applied[-1].data == 123.0, 20.0,
                          "the command in the state")
    response = controller.call("step")
    assert not response.success and "lockstep" in response.message
    # The plant falls behind wall time (each tick advances at most 10 periods) and says so.
    controller.spin_until(lambda: controller.diagnostics, 20.0, "diagnostics")
    loop = next(status for status in controller.diagnostics[-1].status
                if status.name.endswith("loop"))
    values = {item.key: item.value for item in loop.values}
    assert float(values["behind_wall_time_ms"]) > 0.0 and "behind wall time" in loop.message
    code, seconds = process.stop(signal.SIGTERM)  # ticks stay short however far behind
    assert code == 0 and seconds < 1.0


def test_parameters_are_declared_with_descriptors(lockstep_node):
    from rcl_interfaces.srv import DescribeParameters

    controller, _ = lockstep_node()
    client = controller.node.create_client(
        DescribeParameters, f"{controller.service_prefix}/describe_parameters")
    controller.spin_until(client.service_is_ready, 20.0, "describe_parameters")
    future = client.call_async(DescribeParameters.Request(
        names=["geometry.outer_diameter", "geometry.half_angle", "sim.mode",
               "friction.model"]))
    controller.spin_until(future.done, 20.0, "describe_parameters answer")
    outer, angle, mode, model = future.result().descriptors
    assert "[m]" in outer.description and outer.additional_constraints == "0.001 <= value <= 10"
    assert "live" in outer.description or "next step" in outer.description
    assert angle.additional_constraints == "1 <= value < 90" and "[deg]" in angle.description
    assert mode.read_only and "realtime, lockstep" in mode.description
    assert "fixed, velocity, temperature, temperature_velocity" in model.description
