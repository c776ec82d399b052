"""Recordings read back by independent readers, re-simulated and reviewed."""

import itertools
import json
import math
import signal
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.model.geometry import effective_radius_m
from msg_adapters.messages.state_messages import STATE_TYPES
from support import CONFIG, run_cli

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)
STATE_TOPICS = sorted(f"/clutch/{name}" for name in STATE_TYPES)


@pytest.fixture(scope="module")
def engagement_bag(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("bags") / "engagement"
    result = run_cli("simulate", "--scenario", str(CONFIG / "scenarios/engagement.yaml"),
                     "--record", str(bag))
    assert result.returncode == 0, result.stderr
    return bag


def test_metadata_yaml_describes_a_jazzy_mcap_bag(engagement_bag):
    info = yaml.safe_load((engagement_bag / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["duration"]["nanoseconds"] == 1_000_000_000
    assert info["relative_file_paths"] == ["engagement_0.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert all(counts[topic] == 1001 for topic in STATE_TOPICS)
    assert counts["/clutch/normal_force"] > 100  # the ramp: sent whenever it changes
    assert info["message_count"] == sum(counts.values())
    for topic in info["topics_with_message_count"]:
        metadata = topic["topic_metadata"]
        assert metadata["serialization_format"] == "cdr"
        assert metadata["offered_qos_profiles"][0]["reliability"] == "reliable"
        assert metadata["type_description_hash"].startswith("RIHS01_")


def test_rosbags_reads_every_message_field_by_field(engagement_bag):
    with AnyReader([engagement_bag]) as reader:
        joint_states = [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in
                        reader.messages([c for c in reader.connections
                                         if c.topic == "/clutch/joint_states"])]
        locked = [reader.deserialize(raw, c.msgtype).data for c, _, raw in
                  reader.messages([c for c in reader.connections
                                   if c.topic == "/clutch/locked"])]
    assert len(joint_states) == 1001
    log_time, first = joint_states[0]
    assert log_time == 0 and first.name == ["base_shaft", "follower_shaft"]
    assert first.velocity.tolist() == [200.0, 0.0]
    log_time, last = joint_states[-1]
    assert log_time == 1_000_000_000 and last.header.stamp.sec == 1
    assert last.velocity[0] == last.velocity[1] == pytest.approx(200.0 / 3.0, rel=1e-12)
    assert locked[0] is False and locked[-1] is True


def test_mcap_ros2_decodes_the_same_values_and_metadata_records(engagement_bag):
    with open(next(engagement_bag.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        assert summary.chunk_indexes and {i.compression for i in summary.chunk_indexes} <= {
            "zstd", "lz4"}
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        torques = {message.log_time: decoded.data for _, _, message, decoded in
                   reader.iter_decoded_messages(topics=["/clutch/clutch_torque"])}
    params = {k: json.loads(v) for k, v in metadata["clutch_sim.parameters"].items()}
    assert params["initial.base_speed"] == 200.0 and params["friction.kinetic_coefficient"] == 0.3
    scenario = yaml.safe_load(metadata["clutch_sim.scenario"]["yaml"])
    assert scenario["inputs"]["normal_force"][-1] == [0.3, 1500.0]
    assert metadata["clutch_sim.run"]["source"] == "simulate"
    assert metadata["clutch_sim.run"]["version"]
    # At 0.2 s the ramp is at 750 N and the clutch slips: tau = kK FN r_eff.
    assert torques[200_000_000] == pytest.approx(0.3 * 750.0 * RADIUS_M, rel=1e-12)


def test_recorded_cdr_decodes_with_rclpy_like_the_published_messages(engagement_bag):
    with AnyReader([engagement_bag]) as reader:
        connection = next(c for c in reader.connections if c.topic == "/clutch/temperature")
        _, _, raw = next(iter(reader.messages([connection])))
    from sensor_msgs.msg import Temperature

    message = deserialize_message(raw, Temperature)
    assert message.temperature == pytest.approx(300.0 - 273.15)
    assert message.header.frame_id == "clutch_sim"


def test_resimulate_of_a_simulate_bag_is_bit_identical(engagement_bag):
    result = run_cli("resimulate", str(engagement_bag))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "bit-identical" in result.stdout and "1001 ticks" in result.stdout


def test_resimulate_with_a_changed_parameter_reports_the_deviation(engagement_bag, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    plant: {follower_inertia: 0.3}\n")
    out = tmp_path / "changed"
    result = run_cli("resimulate", str(engagement_bag), "--params", str(params),
                     "--record", str(out))
    assert result.returncode == 1
    lines = {line.split()[0]: line.split() for line in result.stdout.splitlines() if line}
    # Final speed 200 * 0.1 / (0.1 + J_F): 66.67 rad/s recorded, 50 with J_F = 0.3.
    assert float(lines["base_speed"][1]) >= 200.0 / 3.0 - 50.0
    assert "above the tolerance" in result.stdout
    review = json.loads(run_cli("review", str(out), "--json").stdout)
    assert review["final_base_speed_rad_s"] == pytest.approx(50.0, rel=1e-9)
    assert run_cli("resimulate", str(out)).returncode == 0  # the new bag is itself exact


def test_review_numbers_match_the_closed_form(engagement_bag, tmp_path):
    result = run_cli("review", str(engagement_bag), "--json", "--plot", str(tmp_path / "r.png"))
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    jb, jf, w0, kk = 0.1, 0.2, 200.0, 0.3
    heat = 0.5 * jb * jf / (jb + jf) * w0**2
    assert summary["duration_s"] == pytest.approx(1.0)
    [engagement] = summary["engagements"]
    # Force above the 1 N threshold from the first period after 0.1 s; then the ramp
    # 7500 N/s removes |w| at kK r (1/JB + 1/JF) * 7500 (t - 0.1)^2 / 2.
    assert engagement["start_s"] == pytest.approx(0.101)
    lock_s = 0.1 + math.sqrt(2 * w0 / (kk * RADIUS_M * (1 / jb + 1 / jf) * 7500.0))
    assert engagement["lock_s"] == pytest.approx(lock_s, abs=0.002)
    assert summary["lock_times_s"] == [engagement["lock_s"]]
    assert engagement["slip_energy_j"] == pytest.approx(heat, rel=1e-9)
    assert summary["peak_temperature_k"] == pytest.approx(300.0 + heat / 50.0, rel=1e-12)
    # Peak slip power at max of kK r F(t) |w(t)| during the ramp, a few kW.
    assert 5_000 < engagement["peak_slip_power_w"] < 15_000
    assert summary["overruns"] == 0 and summary["rejected_commands"] == {}
    png = (tmp_path / "r.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_review_compare_overlays_two_runs(engagement_bag, tmp_path):
    other = tmp_path / "other"
    run_cli("simulate", "--scenario", str(CONFIG / "scenarios/lock_and_breakaway.yaml"),
            "--record", str(other))
    result = run_cli("review", str(engagement_bag), "--compare", str(other), "--plot",
                     str(tmp_path / "c.png"))
    assert result.returncode == 0, result.stderr
    lock_lines = [line for line in result.stdout.splitlines() if line.startswith("lock at")]
    assert len(lock_lines) == 2 and str(other) in result.stdout
    assert (tmp_path / "c.png").stat().st_size > 20_000


def test_an_existing_bag_is_not_overwritten_unless_asked(engagement_bag, tmp_path):
    bag = tmp_path / "bag"
    scenario = str(CONFIG / "scenarios/engagement.yaml")
    assert run_cli("simulate", "--scenario", scenario, "--record", str(bag)).returncode == 0
    before = (bag / "metadata.yaml").read_bytes()
    result = run_cli("simulate", "--scenario", scenario, "--record", str(bag))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert str(bag) in result.stderr and "overwrite" in result.stderr
    assert (bag / "metadata.yaml").read_bytes() == before
    assert run_cli("simulate", "--scenario", scenario, "--record", str(bag),
                   "--overwrite").returncode == 0


def test_a_missing_parent_directory_is_a_clear_error(tmp_path):
    result = run_cli("simulate", "--scenario", str(CONFIG / "scenarios/engagement.yaml"),
                     "--record", str(tmp_path / "no" / "such" / "bag"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "no/such" in result.stderr


def test_node_recording_is_complete_after_sigterm(lockstep_node, tmp_path):
    bag = tmp_path / "node_bag"
    controller, process = lockstep_node("-p", "initial.base_speed:=100.0", "-p",
                                        "record.enabled:=true", "-p", f"record.path:={bag}")
    controller.publish("normal_force", 400.0)
    controller.step(50)
    controller.publish("normal_force", math.nan)  # recorded as an event, never as a number
    controller.step(10)
    code, _ = process.stop(signal.SIGTERM)
    assert code == 0
    review = json.loads(run_cli("review", str(bag), "--json").stdout)
    assert review["rejected_commands"] == {"normal_force": 1}
    assert review["source"] == "node" and review["mode"] == "lockstep"
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        events = [json.loads(reader.deserialize(data, c.msgtype).data)
                  for c, _, data in reader.messages()
                  if c.topic == "/clutch/clutch_sim/events"]
    assert topics["/clutch/joint_states"] == 61  # t = 0 and 60 steps
    assert topics["/clutch/normal_force"] == 1
    assert events == [{"action": "command_rejected", "command": "normal_force",
                       "value": "nan", "reason": "not finite"}]
    result = run_cli("resimulate", str(bag))
    assert result.returncode == 0 and "bit-identical" in result.stdout, result.stdout


@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
def test_recovery_after_sigkill_of_a_recording_node(lockstep_node, tmp_path):
    bag = tmp_path / "killed"
    controller, process = lockstep_node("-p", "record.enabled:=true", "-p",
                                        f"record.path:={bag}", "-p", "initial.base_speed:=50.0",
                                        mode="realtime")
    seen = controller.received["joint_states"]
    start = time.monotonic()
    controller.spin_until(lambda: time.monotonic() - start > 3.0, 10.0, "3 s of recording")
    process.process.kill()
    last_seen_ns = max(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in seen)
    process.process.wait(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    result = run_cli("recover", str(bag))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("recovered ")
    with AnyReader([bag]) as reader:
        stamps = [t for c, t, _ in reader.messages(
            [c for c in reader.connections if c.topic == "/clutch/joint_states"])]
    # Everything up to at most one second before the kill survived.
    assert stamps and last_seen_ns - stamps[-1] < 1_000_000_000
    # 3 s at 1 kHz: a loaded VM that stalls the node leaves fewer ticks, but hundreds.
    assert stamps == sorted(stamps) and len(stamps) > 300
    assert run_cli("review", str(bag)).returncode == 0


def test_the_published_and_recorded_bytes_decode_to_the_state_messages(tmp_path):
    """The node publishes and records CDR it encodes itself: rclpy must read back the
    messages a hand-built rclpy node would publish for the same sample."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState, Temperature
    from std_msgs.msg import Bool, Float64

    from clutch_sim.config.parameters import validate
    from clutch_sim.run.recording_names import run_topic_names
    from clutch_sim.run.session import Session
    from msg_adapters.messages.state_messages import StateEncoder
    from msg_adapters.recorder import Recorder

    params = validate({"initial.base_speed": 123.25, "joints.base_name": "crank"})
    session = Session(params)
    session.receive("normal_force", 800.0)
    session.tick()
    tick = session.tick(3)
    sample = tick.sample
    states = StateEncoder(params, "clutch_sim", with_clock=True).encode(sample)
    nanoseconds = round(sample.time_s * 1e9)
    stamp = Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)
    assert (stamp.sec, stamp.nanosec) == (0, 3_000_000)  # 3 publish periods of 1 ms
    joints = JointState(name=["crank", "follower_shaft"],
                        position=[sample.base_angle_rad, sample.follower_angle_rad],
                        velocity=[sample.base_speed_rad_s, sample.follower_speed_rad_s],
                        effort=[-sample.clutch_torque_nm, sample.clutch_torque_nm])
    joints.header.stamp = stamp
    temperature = Temperature(temperature=sample.temperature_k - 273.15)
    temperature.header.stamp, temperature.header.frame_id = stamp, "clutch_sim"
    expected = {"joint_states": joints, "temperature": temperature, "clock": Clock(clock=stamp),
                "clutch_torque": Float64(data=sample.clutch_torque_nm),
                "slip": Float64(data=sample.slip_rad_s),
                "applied_normal_force": Float64(data=sample.normal_force_n),
                "power": Float64(data=sample.power_w),
                "shift_position": Float64(data=sample.shift_position_m),
                "locked": Bool(data=sample.locked), "engaged": Bool(data=sample.engaged),
                "faulted": Bool(data=sample.faulted)}
    assert sample.clutch_torque_nm != 0.0 and sample.engaged
    for role, message in expected.items():
        assert deserialize_message(states[role], type(message)) == message, role
    assert set(states) == {*STATE_TYPES, "clock"}

    names = {**run_topic_names("/clutch", "clutch_sim"), "clock": "/clock"}
    recorder = Recorder(tmp_path / "b", overwrite=False, topic_names=names, params=params,
                        run_info={}, extra_types={"clock": Clock})
    recorder.record_tick(tick, states)
    recorded = {channel: data for channel, data, *_ in recorder._pending}
    for role in states:
        assert recorded[recorder._channels[role]] is states[role], role
    recorder.close()


def test_a_full_disk_stops_the_recording_not_the_plant(lockstep_node, tmp_path):
    bag = tmp_path / "full"
    controller, process = lockstep_node(
        "-p", "record.enabled:=true", "-p", f"record.path:={bag}", "-p",
        "initial.base_speed:=100.0", file_size_limit_bytes=20_000)

    def recording_error():
        return any(s.name.endswith("recording") and s.level == b"\x02"
                   for a in controller.diagnostics for s in a.status)

    deadline = time.monotonic() + 60.0
    while not recording_error():
        assert time.monotonic() < deadline, "the recording never failed"
        controller.step(50)
    message = next(s.message for a in controller.diagnostics for s in a.status
                   if s.name.endswith("recording") and s.level == b"\x02")
    assert "recording to" in message and "stopped" in message
    before = controller.step()["joint_states"].header.stamp
    after = controller.step(10)["joint_states"].header.stamp  # the plant goes on
    assert (after.sec, after.nanosec) > (before.sec, before.nanosec)
    assert process.stop()[0] == 0
    assert not (bag / "metadata.yaml").exists()  # not passed off as a complete bag


def test_resimulate_refuses_a_changed_publish_rate(engagement_bag, tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sim: {publish_rate: 500.0}\n")
    result = run_cli("resimulate", str(engagement_bag), "--params", str(params))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "sim.publish_rate' = 500.0: must stay at the recorded 1000 Hz" in result.stderr


@pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark
@pytest.mark.parametrize("publish_clock", [False, True])
def test_a_realtime_node_stamps_with_its_ros_clock_unless_it_publishes_clock(
        lockstep_node, tmp_path, publish_clock):
    """Without /clock, stamps and log times are the node's ROS time at start plus the
    simulated time, so the bag lines up with a controller's own recording; the offset is
    kept in integer ns and re-simulation stays bit-identical. With /clock, simulated time."""
    bag = tmp_path / "bag"
    started_ns = time.time_ns()
    controller, process = lockstep_node(
        "-p", "record.enabled:=true", "-p", f"record.path:={bag}", "-p",
        "initial.base_speed:=50.0", "-p", f"sim.publish_clock:={str(publish_clock).lower()}",
        mode="realtime")
    controller.publish("normal_force", 300.0)
    seen = controller.received["joint_states"]
    arrivals_ns = []  # (arrival, stamp) in ROS time
    controller.node.create_subscription(
        JointState, "/clutch/joint_states", lambda m: arrivals_ns.append(
            (time.time_ns(), m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)), 100)
    controller.spin_until(lambda: len(arrivals_ns) > 200, 20.0, "200 states")
    controller.diagnostics.clear()  # the node's own account of how far it fell behind
    controller.spin_until(lambda: any(status.name.endswith(": loop")
                                      for message in controller.diagnostics
                                      for status in message.status), 10.0, "diagnostics")
    behind_ns = max(1e6 * float(value.value) for message in controller.diagnostics
                    for status in message.status if status.name.endswith(": loop")
                    for value in status.values if value.key == "behind_wall_time_ms")
    controller.close()
    process.stop()
    stamps = [s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in seen]
    if not publish_clock:  # a state is as old as its delivery (and the periods the node
        # reports it lost to a starved CPU), not the node's start-up
        assert min(arrival - stamp for arrival, stamp in arrivals_ns) < 50_000_000 + behind_ns
    # One stamp per period (a loop that fell behind catches up by whole periods).
    assert all(b > a and (b - a) % 1_000_000 == 0 for a, b in itertools.pairwise(stamps))
    run = load_run(bag)
    if publish_clock:
        assert run.time_offset_ns == 0 and stamps[0] < 10**10
    else:
        # The ROS time at start, within the seconds it took to start the node.
        assert 0 < run.time_offset_ns - started_ns < 30 * 10**9
        assert stamps[0] - run.time_offset_ns < 10**10
    # The bag's own timeline: its start is the node's start (not 1970 without /clock).
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert metadata["starting_time"]["nanoseconds_since_epoch"] == run.time_offset_ns
    assert run.ticks[0].time_ns == 0
    assert all(tick.time_ns % 1_000_000 == 0 for tick in run.ticks)  # simulated time
    comparison = resimulate(run)
    assert comparison.ticks == len(run.ticks) and comparison.largest == 0.0
