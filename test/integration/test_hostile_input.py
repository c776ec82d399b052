"""Whatever a controller or a scenario sends, nothing non-finite leaves the plant: not on a
topic, not in a CSV, not in a bag. Commands beyond their limits are rejected like NaN; a
state beyond its limits stops the plant with an error until ~/reset; start-up mistakes are
one clear line."""

import array
import csv
import json
import math
import signal
import subprocess
import time

import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64

from support import (
    CONFIG,
    ROOT,
    NodeProcess,
    child_env,
    node_command,
    run_cli,
    unique_domain_id,
)

HOSTILE = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e308, -1e308, 5e-324, 1e6 + 1.0,
           -1e7)
COMMANDS = ("normal_force", "shift_force", "drive_torque", "load_torque")


def numbers(message) -> list[float]:
    """Every float of a ROS message (rclpy or rosbags), nested fields and arrays included."""
    if isinstance(message, float):  # numpy's float64 too
        return [message]
    if message is None or isinstance(message, (bool, int, str, bytes)):
        return []
    if isinstance(message, (list, tuple, array.array)) or type(message).__name__ == "ndarray":
        return [v for item in message for v in numbers(item)]
    rclpy_fields = getattr(message, "get_fields_and_field_types", None)
    fields = rclpy_fields() if rclpy_fields else message.__dataclass_fields__  # or rosbags
    return [v for name in fields for v in numbers(getattr(message, name))]


def test_the_number_finder_sees_every_float_of_both_message_kinds(tmp_path):
    from sensor_msgs.msg import JointState

    state = JointState(position=[1.0, 2.0], velocity=[math.nan, 3.0], effort=[4.0, 5.0])
    state.header.stamp.sec = 7
    found = numbers(state)
    assert len(found) == 6 and math.isnan(found[2])
    bag = tmp_path / "bag"
    assert run_cli("simulate", "--scenario", str(CONFIG / "scenarios/engagement.yaml"),
                   "--record", str(bag)).returncode == 0
    joint_states = [m for topic, m in bag_messages(bag) if topic.endswith("joint_states")]
    assert len(numbers(joint_states[0])) == 6


def bag_messages(bag) -> list[tuple[str, object]]:
    with AnyReader([bag]) as reader:
        return [(c.topic, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]


def events_of(messages) -> list[dict]:
    return [json.loads(m.data) for topic, m in messages if topic.endswith("/events")]


# Headless ----------------------------------------------------------------------------------
@pytest.mark.parametrize("inputs, culprit", [
    ("normal_force: [[0.0, 1.0e300]]\n  drive_torque: [[0.0, 1.0e300]]\n"
     "  load_torque: [[0.0, -1.0e300]]", "inputs.normal_force at t = 0 s: 1e+300 is beyond "
                                         "limits.max_force (1e+06 N)"),
    ("load_torque: [[0.0, 0.0], [0.5, -1.0e308]]",
     "inputs.load_torque at t = 0.5 s: -1e+308 is beyond limits.max_torque (1e+06 N m)"),
])
def test_a_scenario_beyond_the_command_limits_is_refused_before_anything_runs(
        cli, tmp_path, inputs, culprit):
    scenario = tmp_path / "hostile.yaml"
    scenario.write_text(f"duration: 0.1\ninputs:\n  {inputs}\n")
    out = tmp_path / "run.csv"
    result = cli("simulate", "--scenario", str(scenario), "--csv", str(out), "--record",
                 str(tmp_path / "bag"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert culprit in result.stderr and "hostile.yaml" in result.stderr
    assert not out.exists() and not (tmp_path / "run.csv.partial").exists()
    assert not (tmp_path / "bag").exists()


def test_a_headless_run_stops_at_the_speed_limit_and_keeps_only_finite_numbers(cli,
                                                                               tmp_path):
    """A free base shaft: w(t) = w0 + tau t / J_B = 100.5 + 1000 t / 0.1 passes
    limits.max_speed = 1100 rad/s at t = 0.09995 s, within the step that ends at 0.1 s."""
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    limits: {max_speed: 1100.0}\n")
    scenario = tmp_path / "spin.yaml"
    scenario.write_text("duration: 0.5\ninitial: {base_speed: 100.5}\n"
                        "inputs:\n  drive_torque: [[0.0, 1000.0]]\n")
    out, bag = tmp_path / "run.csv", tmp_path / "bag"
    result = cli("simulate", "--params", str(params), "--scenario", str(scenario), "--csv",
                 str(out), "--record", str(bag))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "plant stopped at t = 0.1000 s: base shaft speed" in result.stderr
    assert "beyond limits.max_speed (1100 rad/s)" in result.stderr
    assert not out.exists()  # the rows so far stay in the .partial file, marked incomplete
    with open(tmp_path / "run.csv.partial", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert all(math.isfinite(float(v)) for row in rows for k, v in row.items()
               if k not in ("locked", "engaged", "faulted"))
    assert max(abs(float(row["base_speed"])) for row in rows) <= 1100.0
    messages = bag_messages(bag)
    assert all(math.isfinite(v) for _, m in messages for v in numbers(m))
    stops = [e for e in events_of(messages) if e["action"] == "plant_stopped"]
    assert len(stops) == 1 and "limits.max_speed" in stops[0]["reason"]
    resimulated = run_cli("resimulate", str(bag))
    assert resimulated.returncode == 0 and "bit-identical" in resimulated.stdout


# Through the node ----------------------------------------------------------------------------
@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
def test_a_recording_realtime_node_fed_hostile_commands_never_outputs_a_non_finite_number(
        lockstep_node, tmp_path):
    bag = tmp_path / "hostile_bag"
    controller, process = lockstep_node("-p", "initial.base_speed:=100.0", "-p",
                                        "record.enabled:=true", "-p", f"record.path:={bag}",
                                        "-p", "faults.enabled:=true", "-p",
                                        "faults.trigger:=external", mode="realtime")
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    publishers = {name: controller.node.create_publisher(Float64, f"/clutch/{name}", reliable)
                  for name in COMMANDS}
    controller.spin_until(lambda: all(p.get_subscription_count() for p in publishers.values()),
                          20.0, "the node's command subscriptions")
    # Parameters no real clutch has are refused, like every bad value.
    for name, value in (("plant.follower_inertia", 1e-300),
                        ("friction.kinetic_coefficient", 1e200)):
        result = controller.set_parameter(name, ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        assert not result.successful and name in result.reason
    for round_number in range(6):
        for value in HOSTILE:
            for name in COMMANDS:
                publishers[name].publish(Float64(data=value))
            publishers["normal_force"].publish(Float64(data=800.0))  # sensible between
            controller.executor.spin_once(timeout_sec=0.01)
        for index in range(200):  # a burst
            publishers[COMMANDS[index % 4]].publish(Float64(data=HOSTILE[index % len(HOSTILE)]))
        # The largest accepted drive torque spins the base past limits.max_speed (1e5 rad/s
        # at 1e6 N m / 0.1 kg m^2 within 10 ms): the plant stops, a reset recovers it.
        publishers["drive_torque"].publish(Float64(data=1e6))
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline:
            controller.executor.spin_once(timeout_sec=0.01)
        publishers["drive_torque"].publish(Float64(data=0.0))
        controller.call("trigger_fault" if round_number % 2 else "reset")
    controller.call("reset")
    controller.spin_until(lambda: len(controller.diagnostics) >= 2, 10.0, "diagnostics")
    code, _ = process.stop(signal.SIGTERM)
    assert code == 0
    received = [m for messages in controller.received.values() for m in messages]
    # About 2.5 s at 1 kHz: fewer arrive when a loaded VM stalls the node, but hundreds do.
    assert len(controller.received["joint_states"]) > 500
    assert all(math.isfinite(v) for m in received for v in numbers(m))
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for m in controller.received["joint_states"]]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # time runs on
    messages = bag_messages(bag)
    assert all(math.isfinite(v) for _, m in messages for v in numbers(m))
    events = events_of(messages)
    assert {"plant_stopped", "command_rejected", "reset", "trigger_fault"} <= {
        e["action"] for e in events}
    rejected = [e for e in events if e["action"] == "command_rejected"]
    assert {e["value"] for e in rejected} >= {"nan", "inf", "-inf", "1e+300", "-1e+308"}
    assert all(float(e["value"]) != 5e-324 for e in rejected)  # tiny but finite: accepted


def test_a_lockstep_node_stops_at_the_speed_limit_and_a_reset_recovers_it(lockstep_node,
                                                                          tmp_path):
    """The first ~/step applies the drive torque from t = 1 ms on (inputs hold over a period),
    so w(t) = 900.5 + 1000 (t - 0.001) / 0.1 passes limits.max_speed = 1000 rad/s at
    t = 0.01095 s, within the step of 10 kHz that ends at 11 ms: the 11th ~/step stops."""
    bag = tmp_path / "stop_bag"
    controller, process = lockstep_node("-p", "limits.max_speed:=1000.0", "-p",
                                        "initial.base_speed:=900.5", "-p",
                                        "record.enabled:=true", "-p", f"record.path:={bag}")
    controller.publish("drive_torque", 1000.0)
    answers = [controller._call_and_collect("step") for _ in range(16)]
    successes = [response.success for response, _ in answers]
    assert successes == [True] * 10 + [False] * 6
    assert "plant stopped at t = 0.0110 s: base shaft speed" in answers[10][0].message
    assert "beyond limits.max_speed (1000 rad/s)" in answers[10][0].message
    held = [state["joint_states"] for _, state in answers[9:]]  # the last good one on
    assert all(list(js.velocity) == list(held[0].velocity) for js in held)
    assert list(held[0].velocity) == pytest.approx([990.5, 0.0], abs=1e-9)  # w(10 ms)
    assert [js.header.stamp.nanosec for js in held] == [
        1_000_000 * n for n in range(10, 17)]  # the stamps go on while the plant stands

    def error_reported():
        return any(status.name.endswith("clutch") and status.level == b"\x02"
                   and "limits.max_speed" in status.message
                   for array in controller.diagnostics for status in array.status)

    controller.spin_until(error_reported, 10.0, "diagnostics ERROR with the reason")
    controller.publish("drive_torque", 0.0)
    state = controller.reset()  # ~/reset, then one step
    assert list(state["joint_states"].velocity) == [900.5, 0.0]
    assert controller.call("step").success
    assert process.stop(signal.SIGTERM)[0] == 0
    messages = bag_messages(bag)
    assert all(math.isfinite(v) for _, m in messages for v in numbers(m))
    assert [e["action"] for e in events_of(messages)] == ["plant_stopped", "reset"]
    resimulated = run_cli("resimulate", str(bag))
    assert resimulated.returncode == 0 and "bit-identical" in resimulated.stdout


# Start-up ----------------------------------------------------------------------------------
@pytest.mark.parametrize("arguments, culprit", [
    (["--params-file", "TYPO"], "'friction.kinetc_coefficient' = 0.2: unknown parameter (did "
                                "you mean 'friction.kinetic_coefficient'?)"),
    (["-p", "frictoin.model:=fixed"], "'frictoin.model' = 'fixed': unknown parameter (did you "
                                      "mean 'friction.model'?)"),
    (["--params-file", "/nonexistent/p.yaml"], "parameters file '/nonexistent/p.yaml' does "
                                               "not exist"),
    (["--params-file", "BROKEN"], "Couldn't parse params file"),
    (["-p", "plant.follower_inertia:=1e-300"], "'plant.follower_inertia' = 1e-300: must be "
                                               "at least 1e-06"),
])
def test_the_node_refuses_a_bad_start_in_one_line(tmp_path, arguments, culprit):
    typo, broken = tmp_path / "typo.yaml", tmp_path / "broken.yaml"
    typo.write_text("clutch_sim:\n  ros__parameters:\n    friction:\n"
                    "      kinetc_coefficient: 0.2\n")
    broken.write_text("clutch_sim: [\n")
    arguments = [{"TYPO": str(typo), "BROKEN": str(broken)}.get(a, a) for a in arguments]
    done = subprocess.run(node_command(*arguments), cwd=ROOT, capture_output=True, text=True,
                          timeout=60, env=child_env(), check=False)
    assert done.returncode == 2
    assert culprit in done.stderr and "Traceback" not in done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("clutch_sim_node")]
    assert len(lines) == 1


def test_the_shipped_parameters_file_starts_the_node():
    """The refusal of unknown names accepts every name the shipped file uses and rclpy's
    own: the node starts with config/cone_clutch.yaml and runs until it is stopped."""
    node = NodeProcess(unique_domain_id(), ["--params-file", str(CONFIG / "cone_clutch.yaml"),
                                            "-p", "use_sim_time:=false", "-p",
                                            "sim.mode:=lockstep"])
    time.sleep(3.0)
    running = node.process.poll() is None
    code, _ = node.stop(signal.SIGINT, timeout_s=10.0)
    assert running, node.output()[1]
    assert code == 0
