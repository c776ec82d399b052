"""Impaired runs in bags (issue 25): a lockstep node's recording read back by independent
readers, loaded with the plant's exact values, re-simulated bit for bit (and caught when a
published value is altered), and the same run recorded headless by `simulate --record`."""

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.analysis.review import review
from clutch_sim.bag.reader import read_bag
from clutch_sim.config.params_file import load_params
from clutch_sim.sim_time import to_ns
from support import ROOT, child_env, run_cli, unique_domain_id

PERIOD_NS = 1_000_000  # the default 1 kHz
TICKS = 201  # 0 to 0.2 s
RESET_TICK = 100  # the scenario's reset at 0.1 s
NS = "/clutch"
NODE = f"{NS}/clutch_sim"
DELAYS = {"joint_states": 2, "temperature": 3, "power": 1}  # periods, as configured below
IMPAIRMENTS = """\
    impairments:
      names: [speed_sensor, joint_link, temperature_link, power_link, torque_estimate,
              force_link]
      speed_sensor: {topic: joint_states, field: velocity, joint: base_shaft, bias: 0.2,
                     noise_std: 0.5, seed: 1}
      joint_link: {topic: joint_states, drop_rate: 0.2, delay: 0.002, seed: 2}
      temperature_link: {topic: temperature, delay: 0.003, seed: 3}
      power_link: {topic: power, delay: 0.001, drop_rate: 0.1, seed: 5}
      torque_estimate: {topic: clutch_torque, field: data, hold_periods: 3, delay: 0.002,
                        seed: 4}
      force_link: {topic: normal_force, delay: 0.002, drop_rate: 0.3, seed: 6}
"""
SCENARIO = """\
duration: 0.2
initial: {base_speed: 20.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 0.0], [0.02, 0.0], [0.12, 1500.0]]
events:
  - {time: 0.1, action: reset}
"""
# A lockstep node in-process, fed as `simulate` feeds a scenario: the ramp's value for the
# coming tick every period (an impaired command is sent every period), ~/reset before the
# tick the scenario resets at.
NODE_SCRIPT = f"""\
import sys
import rclpy
import msg_adapters.ros_env  # noqa: F401
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from clutch_sim.run.scenario import load_scenario
from msg_adapters.node import ClutchSimNode

params, scenario, bag = sys.argv[1:]
ramp = load_scenario(scenario).profiles["normal_force"]
rclpy.init(args=["node", "--ros-args", "--params-file", params, "-r", "__ns:={NS}",
                 "-p", "sim.mode:=lockstep", "-p", "initial.base_speed:=20.0",
                 "-p", "record.enabled:=true", "-p", "record.path:=" + bag])
node = ClutchSimNode()
node.start()
send = node._command_callback("normal_force")  # what a message's arrival calls
for tick in range(1, {TICKS}):
    if tick == {RESET_TICK}:
        node._on_reset(Trigger.Request(), Trigger.Response())
    send(Float64(data=ramp(node.session.next_tick_time_s())))
    node.tick()
node.close_recording()
node.destroy_node()
rclpy.shutdown()
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("impaired")
    (directory / "params.yaml").write_text("/**:\n  ros__parameters:\n" + IMPAIRMENTS)
    (directory / "plain.yaml").write_text("/**:\n  ros__parameters:\n    sim: {mode: lockstep}\n")
    (directory / "scenario.yaml").write_text(SCENARIO)
    (directory / "node.py").write_text(NODE_SCRIPT)
    return directory


@pytest.fixture(scope="module")
def node_bag(files) -> Path:
    bag = files / "node_bag"
    result = subprocess.run([sys.executable, str(files / "node.py"), str(files / "params.yaml"),
                             str(files / "scenario.yaml"), str(bag)], cwd=ROOT,
                            capture_output=True, text=True, timeout=120, check=False,
                            env=child_env(unique_domain_id()))
    assert result.returncode == 0, result.stderr
    return bag


@pytest.fixture(scope="module")
def recorded(node_bag):
    """The node's bag as the mcap library reads it (decoded, and raw bytes)."""
    return read_bag(node_bag, keep_raw=True)


def times(bag, topic: str) -> list[int]:
    return [m.log_time_ns for m in bag.messages(topic)]


def sample_tick(published_tick: int, delay: int) -> int:
    """The tick whose sample a link of `delay` periods publishes at `published_tick`: its
    queue starts, and restarts at the reset, full of the first sample (issue 25)."""
    start = RESET_TICK if published_tick >= RESET_TICK else 0
    return max(published_tick - delay, start)


def test_the_bag_holds_the_states_as_published_with_truth_drops_and_events(recorded):
    every_tick = [k * PERIOD_NS for k in range(TICKS)]
    assert times(recorded, f"{NODE}/impairments/dropped") == every_tick
    for name in ("speed_sensor", "torque_estimate"):
        assert times(recorded, f"{NODE}/truth/impairments/{name}") == every_tick
    joint_ticks = {t // PERIOD_NS for t in times(recorded, f"{NS}/joint_states")}
    power_ticks = {t // PERIOD_NS for t in times(recorded, f"{NS}/power")}
    assert 0.6 * TICKS < len(joint_ticks) < TICKS and 0.75 * TICKS < len(power_ticks) < TICKS
    assert times(recorded, f"{NS}/temperature") == every_tick  # delayed, never dropped
    # Each period's statuses name exactly the state topics missing from it.
    for message in recorded.messages(f"{NODE}/impairments/dropped"):
        tick = message.log_time_ns // PERIOD_NS
        statuses = {(s.name, s.hardware_id, s.level, s.message) for s in message.message.status}
        expected = {(topic, link, 1, "dropped") for topic, link, ticks in  # 1: WARN
                    (("joint_states", "joint_link", joint_ticks),
                     ("power", "power_link", power_ticks)) if tick not in ticks}
        assert statuses == expected
    # A delayed message keeps its sample's stamp; the impaired velocity differs from its
    # truth (bias and noise), the other joints' values are exact (delayed).
    truth = {m.log_time_ns: m.message.data
             for m in recorded.messages(f"{NODE}/truth/impairments/speed_sensor")}
    for message in recorded.messages(f"{NS}/joint_states"):
        tick = message.log_time_ns // PERIOD_NS
        stamp = message.message.header.stamp
        sampled = sample_tick(tick, DELAYS["joint_states"])
        assert stamp.sec * 10**9 + stamp.nanosec == sampled * PERIOD_NS
        assert message.message.velocity[0] != truth[sampled * PERIOD_NS]
    for message in recorded.messages(f"{NS}/temperature"):
        stamp = message.message.header.stamp
        assert stamp.sec * 10**9 + stamp.nanosec == PERIOD_NS * sample_tick(
            message.log_time_ns // PERIOD_NS, DELAYS["temperature"])
    # Each delayed or dropping topic's exact message of every tick, in its own type: a
    # published message's bytes are its sample tick's exact ones (joint_states: but for
    # the impaired velocity, which the exact copy holds as its truth).
    for topic in (*DELAYS, "clutch_torque"):
        assert times(recorded, f"{NODE}/truth/states/{topic}") == every_tick, topic
    exact = {topic: dict(recorded.raw[f"{NODE}/truth/states/{topic}"]) for topic in DELAYS}
    for topic, delay in DELAYS.items():
        published = recorded.raw[f"{NS}/{topic}"]
        assert published
        for log_time_ns, data in published:
            sampled = exact[topic][sample_tick(log_time_ns // PERIOD_NS, delay) * PERIOD_NS]
            if topic == "joint_states":
                data, sampled = (deserialize_message(b, JointState) for b in (data, sampled))
                assert sampled.velocity[0] == truth[stamp_ns(sampled)]
                assert (stamp_ns(data), data.position.tolist(), data.velocity[1:].tolist(),
                        data.effort.tolist()) == (stamp_ns(sampled), sampled.position.tolist(),
                                                  sampled.velocity[1:].tolist(),
                                                  sampled.effort.tolist())
            else:
                assert data == sampled, (topic, log_time_ns)
    events = [json.loads(m.message.data) for m in recorded.messages(f"{NODE}/events")]
    dropped = [e for e in events if e["action"] == "command_dropped"]
    assert dropped and all(e == {"action": "command_dropped", "impairment": "force_link"}
                           for e in dropped)
    assert {"action": "reset"} in events


def test_rosbags_reads_the_same_messages(node_bag, recorded):
    with AnyReader([node_bag]) as reader:
        seen: dict[str, list] = {}
        for connection, log_time, raw in reader.messages():
            seen.setdefault(connection.topic, []).append(
                (log_time, reader.deserialize(raw, connection.msgtype), raw))
    assert {topic: len(messages) for topic, messages in seen.items()} == {
        topic: len(messages) for topic, messages in recorded.topics.items()}
    for topic, messages in seen.items():  # the same bytes, in the same order
        assert [(t, bytes(raw)) for t, _, raw in messages] == recorded.raw[topic]
    dropped = [{s.name for s in message.status}
               for _, message, _ in seen[f"{NODE}/impairments/dropped"]]
    assert dropped == [{s.name for s in m.message.status}
                       for m in recorded.messages(f"{NODE}/impairments/dropped")]
    assert [m.data for _, m, _ in seen[f"{NODE}/truth/impairments/torque_estimate"]] == [
        m.message.data for m in recorded.messages(f"{NODE}/truth/impairments/torque_estimate")]


def stamp_ns(message) -> int:
    return message.header.stamp.sec * 10**9 + message.header.stamp.nanosec


def plain_samples(files, run) -> dict[int, object]:
    """The run's applied commands through a plant without impairments: its sample by time
    (ns)."""
    plain = load_params(files / "plain.yaml").replace({"initial.base_speed": 20.0})
    exact = {}

    def keep(tick):
        exact[to_ns(tick.time_s)] = tick.sample
    comparison = resimulate(run, plain, keep)
    assert comparison.largest == 0.0 and comparison.ticks == TICKS
    return exact


def test_a_loaded_run_has_an_exact_sample_every_period_despite_drops(files, node_bag):
    run = load_run(node_bag)
    ticks = run.ticks
    assert [t.time_ns for t in ticks] == [k * PERIOD_NS for k in range(TICKS)]
    assert all(tick.signals for tick in ticks)  # dropped, delayed to past the end: exact
    exact = plain_samples(files, run)
    samples = run.samples()
    assert len(samples) == TICKS
    for sample in samples:
        expected = exact[to_ns(sample.time_s)]
        assert sample.base_speed_rad_s == expected.base_speed_rad_s  # impaired, dropped
        assert sample.clutch_torque_nm == expected.clutch_torque_nm  # held and delayed
        assert sample.base_angle_rad == expected.base_angle_rad  # delayed, dropped
        assert sample.temperature_k == expected.temperature_k  # delayed
        assert sample.power_w == expected.power_w  # delayed, dropped


def test_a_run_read_in_small_batches_gives_the_same_ticks(node_bag, tmp_path, monkeypatch):
    whole = load_run(node_bag).ticks
    bag = copy_bag(node_bag, tmp_path / "chunked", lambda topic, time_ns, data: data,
                   chunk_size=2000)
    monkeypatch.setattr("clutch_sim.bag.stream.BATCH_MESSAGES", 40)
    run = load_run(bag)
    assert len(list(run.blocks())) > 20
    assert run.ticks == whole


def test_review_of_an_impaired_bag_summarises_the_exact_run(files, node_bag, tmp_path):
    # The lock times of the exact run, though joint_states and power drop and lag.
    exact = plain_samples(files, load_run(node_bag))
    locked = [exact[k * PERIOD_NS].locked for k in range(TICKS)]
    lock_times_s = [k * PERIOD_NS * 1e-9 for k in range(1, TICKS)
                    if locked[k] and not locked[k - 1]]
    assert lock_times_s
    assert review(load_run(node_bag)).summary.lock_times_s == lock_times_s
    result = run_cli("review", str(node_bag), "--plot", str(tmp_path / "review.png"),
                     timeout_s=120)
    assert result.returncode == 0, result.stderr
    assert "lock at" in result.stdout and (tmp_path / "review.png").stat().st_size > 0


def test_review_counts_each_impairments_drops_as_the_bag_records_them(node_bag, recorded):
    """Counted independently from the messages the mcap library reads: each state link's
    drops as `impairments/dropped` names them (by hardware_id), each command link's as its
    command_dropped events."""
    counted = dict.fromkeys(("speed_sensor", "joint_link", "temperature_link", "power_link",
                             "torque_estimate", "force_link"), 0)
    for message in recorded.messages(f"{NODE}/impairments/dropped"):
        for status in message.message.status:
            counted[status.hardware_id] += 1
    for message in recorded.messages(f"{NODE}/events"):
        event = json.loads(message.message.data)
        if event["action"] == "command_dropped":
            counted[event["impairment"]] += 1
    assert counted["joint_link"] and counted["power_link"] and counted["force_link"]
    summary = review(load_run(node_bag)).to_dict()
    assert summary["impairments"] == {name: {"dropped": count, "stuck_at_s": []}
                                      for name, count in counted.items()}
    result = run_cli("review", str(node_bag), timeout_s=120)
    assert result.returncode == 0, result.stderr
    assert (f"dropped messages    joint_link: {counted['joint_link']}, power_link: "
            f"{counted['power_link']}, force_link: {counted['force_link']}") in result.stdout


def test_resimulate_passes_bit_for_bit(node_bag):
    result = run_cli("resimulate", str(node_bag), timeout_s=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "bit-identical" in result.stdout
    for name in ("base_speed published", "joint_states dropped", "impairments/dropped",
                 "temperature stamp", "speed_sensor truth"):
        assert name in result.stdout


def test_resimulate_record_repeats_the_recorded_runs_messages_and_command_drops(
        node_bag, recorded, tmp_path):
    """Fed the commands as applied, the re-simulated bag holds what the node's does: the
    state topics as published, their truth, and each command_dropped event at its tick."""
    again = tmp_path / "again"
    result = run_cli("resimulate", str(node_bag), "--record", str(again), timeout_s=120)
    assert result.returncode == 0 and "bit-identical" in result.stdout, result.stdout
    resimulated = read_bag(again, keep_raw=True)
    for topic in (*(f"{NS}/{t}" for t in STATE_AND_IMPAIRMENT_TOPICS),
                  f"{NODE}/impairments/dropped", f"{NODE}/truth/impairments/speed_sensor"):
        assert resimulated.raw[topic] == recorded.raw[topic], topic

    def drops(bag_read):
        return [(m.log_time_ns, m.message.data) for m in bag_read.messages(f"{NODE}/events")
                if json.loads(m.message.data)["action"] == "command_dropped"]
    assert drops(recorded) and drops(resimulated) == drops(recorded)


def copy_bag(source: Path, out_dir: Path, change, chunk_size: int = 1024 * 1024) -> Path:
    """The bag written again by the mcap library's writer, each message's bytes through
    `change(topic, log_time_ns, data)` (None: left out)."""
    out_dir.mkdir()
    with open(next(source.glob("*_0.mcap")), "rb") as stream, \
            open(out_dir / f"{out_dir.name}_0.mcap", "wb") as out:
        reader = make_reader(stream)
        summary = reader.get_summary()
        writer = Writer(out, chunk_size=chunk_size)
        writer.start(profile="ros2", library="test")
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data)
                   for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                 schemas[c.schema_id], c.metadata)
                    for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            data = change(channel.topic, message.log_time, message.data)
            if data is not None:
                writer.add_message(channels[channel.id], message.log_time, data,
                                   message.log_time)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
    return out_dir


def altered_velocity(at_ns: int):
    def change(topic: str, log_time_ns: int, data: bytes) -> bytes:
        if topic != f"{NS}/joint_states" or log_time_ns != at_ns:
            return data
        message = deserialize_message(data, JointState)
        message.velocity[1] = np.nextafter(message.velocity[1], np.inf)  # one ulp
        return serialize_message(message)
    return change


def test_resimulate_fails_on_a_bag_whose_published_value_was_altered(node_bag, recorded,
                                                                      tmp_path):
    at_ns = times(recorded, f"{NS}/joint_states")[50]
    bag = copy_bag(node_bag, tmp_path / "altered", altered_velocity(at_ns))
    assert resimulate(load_run(node_bag)).largest == 0.0  # the copy's source passes
    comparison = resimulate(load_run(bag))
    published = comparison.deviations["follower_speed published"]
    assert published.largest > 0.0 and published.at_time_s == at_ns * 1e-9
    result = run_cli("resimulate", str(bag), timeout_s=120)
    assert result.returncode == 1 and "above the tolerance" in result.stdout


def test_resimulate_fails_on_a_bag_missing_a_published_message(node_bag, recorded, tmp_path):
    # A Temperature is never dropped here: one removed is a drop the streams did not make.
    at_ns = times(recorded, f"{NS}/temperature")[60]
    bag = copy_bag(node_bag, tmp_path / "missing", lambda topic, log_time_ns, data: None if (
        topic == f"{NS}/temperature" and log_time_ns == at_ns) else data)
    dropped = resimulate(load_run(bag)).deviations["temperature dropped"]
    assert dropped.largest == np.inf and dropped.at_time_s == at_ns * 1e-9


STATE_AND_IMPAIRMENT_TOPICS = ("joint_states", "clutch_torque", "slip", "applied_normal_force",
                               "power", "shift_position", "locked", "engaged", "faulted",
                               "temperature")


def test_simulate_record_equals_the_node_bag_message_for_message(files, node_bag, recorded):
    bag = files / "simulate_bag"
    result = run_cli("simulate", "--params", str(files / "params.yaml"), "--scenario",
                     str(files / "scenario.yaml"), "--record", str(bag), timeout_s=120)
    assert result.returncode == 0, result.stderr
    headless = read_bag(bag, keep_raw=True)
    topics = [f"{NS}/{topic}" for topic in STATE_AND_IMPAIRMENT_TOPICS] + [
        f"{NODE}/impairments/dropped", f"{NODE}/truth/impairments/speed_sensor",
        f"{NODE}/truth/impairments/torque_estimate"] + [
        f"{NODE}/truth/states/{topic}" for topic in (*DELAYS, "clutch_torque")]
    for topic in topics:
        assert headless.raw[topic] == recorded.raw[topic], topic
    # The commands as applied and the commands dropped, from the first period a node
    # receives a command on (simulate sends the scenario's value at t = 0 too).
    for topic, action in ((f"{NS}/normal_force", None), (f"{NODE}/events", "command_dropped")):
        def after_start(bag_read, topic=topic, action=action):
            return [(m.log_time_ns, getattr(m.message, "data", None))
                    for m in bag_read.messages(topic) if m.log_time_ns > 2 * PERIOD_NS
                    and (action is None or json.loads(m.message.data)["action"] == action)]
        assert after_start(headless) == after_start(recorded), topic
    result = run_cli("resimulate", str(bag), timeout_s=120)
    assert result.returncode == 0 and "bit-identical" in result.stdout, result.stdout


def message_digest(bag: Path) -> str:
    """Every message's topic, log time and bytes, in order, hashed."""
    digest = hashlib.sha256()
    with open(next(bag.glob("*_0.mcap")), "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            digest.update(f"{channel.topic} {message.log_time} {len(message.data)}".encode())
            digest.update(message.data)
    return digest.hexdigest()


def test_an_unimpaired_bag_has_the_messages_it_had_before_impairments(files, tmp_path):
    # The digest of this recording made before bags held impairments (commit aa9a270), of
    # the scenario at the 200 rad/s it had then.
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(SCENARIO.replace("base_speed: 20.0", "base_speed: 200.0"))
    bag = tmp_path / "plain"
    result = run_cli("simulate", "--scenario", str(scenario), "--record", str(bag),
                     timeout_s=120)
    assert result.returncode == 0, result.stderr
    assert message_digest(bag) == UNIMPAIRED_DIGEST
    reviewed = run_cli("review", str(bag), timeout_s=120)  # without an impairments part
    assert reviewed.returncode == 0 and "impaired run" not in reviewed.stdout
    assert reviewed.stdout.rstrip().splitlines()[-1].startswith("loop overruns ")
    assert "impairments" not in review(load_run(bag)).to_dict()


UNIMPAIRED_DIGEST = "678f36f8c0ce37e1314e32d313599c8fff7ebe43095c95bd4e13d5ab0603d4c8"


def test_resimulate_checks_every_period_of_a_field_whose_topic_has_no_link(files, tmp_path):
    """A held and biased torque estimate without a delay or drop: one ulp changed in a late
    period of the bag is found (the comparison covers every tick, not a block's first)."""
    params = tmp_path / "held.yaml"
    params.write_text("/**:\n  ros__parameters:\n    impairments:\n      names: [torque]\n"
                      "      torque: {topic: clutch_torque, field: data, hold_periods: 3,"
                      " bias: 0.5, seed: 1}\n")
    bag = tmp_path / "held"
    done = run_cli("simulate", "--params", str(params), "--scenario",
                   str(files / "scenario.yaml"), "--record", str(bag), timeout_s=120)
    assert done.returncode == 0, done.stderr
    at_ns = times(read_bag(bag), f"{NS}/clutch_torque")[150]

    def change(topic: str, log_time_ns: int, data: bytes) -> bytes:
        if topic != f"{NS}/clutch_torque" or log_time_ns != at_ns:
            return data
        value = np.frombuffer(data, "<f8", 1, 4)[0]
        return data[:4] + np.nextafter(value, np.inf).tobytes() + data[12:]
    altered = copy_bag(bag, tmp_path / "altered", change)
    assert resimulate(load_run(bag)).largest == 0.0
    deviation = resimulate(load_run(altered)).deviations["clutch_torque published"]
    assert deviation.largest > 0.0 and deviation.at_time_s == at_ns * 1e-9
