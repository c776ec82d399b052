"""`clutch-sim replay` end to end: a bag recorded by `clutch-sim simulate` is played back by
the real command in its own process, to an in-test subscriber on its own ROS domain.

Times are integers in nanoseconds unless a name says otherwise (``_s``: seconds, ``_us``:
microseconds). Every wait has a timeout and every replay process is killed at the end.
Timing is a property of the machine as much as of the player: the timing assertions take
the best of a few complete replays (counts and contents are asserted on every one), so a
burst of load from other processes does not fail the test.
"""

import itertools
import signal
import statistics
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.bag import BagError
from clutch_sim.bag.reader import read_bag
from msg_adapters.bag_player import PassSpan, load_schedule, message_class
from support import CONFIG, ChildProcess, cli_command, record_scenario, run_cli, unique_domain_id

pytestmark = pytest.mark.xdist_group("wall_clock")  # setup.cfg: never beside a benchmark

try:  # the C++ executor: a callback runs ~0.1 ms sooner, so arrival times are sharper
    from rclpy.experimental import EventsExecutor as _Executor
except ImportError:  # pragma: no cover - an rclpy without it
    from rclpy.executors import SingleThreadedExecutor as _Executor

JOINTS = "/clutch/joint_states"
TORQUE = "/clutch/clutch_torque"
FORCE = "/clutch/normal_force"  # t = 0, then every 1 ms from 0.101 s to 0.3 s
TIMED_TOPICS = (JOINTS, TORQUE, FORCE, "/clutch/locked")
WAIT = ("--wait-for-subscribers", "20")  # ends as soon as every topic has our subscriber
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
MAX_MEDIAN_ERROR_US = 1000.0
TIMING_ATTEMPTS = 3
PROCESS_TIMEOUT_S = 20.0


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """A 0.5 s engagement recorded at 1 kHz, and its contents (raw CDR per topic)."""
    _, recorded = record_scenario(tmp_path_factory.mktemp("replay"))
    return read_bag(recorded, keep_raw=True)


class Listener:
    """In-test subscriber with its own context on `domain_id` (reliable, depth 1000): notes
    every message's arrival on the steady clock and its CDR bytes."""

    def __init__(self, domain_id: int, types: dict[str, str]):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("replay_listener", context=self.context)
        self.executor = _Executor(context=self.context)
        self.executor.add_node(self.node)
        self.arrivals: dict[str, list[tuple[int, bytes]]] = {topic: [] for topic in types}
        for topic, type_name in types.items():
            self.node.create_subscription(message_class(type_name), topic,
                                          self._noter(self.arrivals[topic]), RELIABLE,
                                          raw=True)

    @staticmethod
    def _noter(arrivals: list):
        def note(data):
            arrivals.append((time.monotonic_ns(), data))
        return note

    def clear(self) -> None:
        for arrivals in self.arrivals.values():
            arrivals.clear()

    def spin_once(self, timeout_s: float = 0.01) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def listen(bag):
    """Factory: a Listener on a fresh domain for some of the bag's topics (plus /clock if
    asked); closed at the end of the test."""
    started = []

    def start(topics, clock: bool = False, of=None) -> tuple[Listener, int]:
        """`of`: the recorded bag the topics are of (the module's engagement by default)."""
        domain_id = unique_domain_id()
        types = {topic: (of or bag).types[topic] for topic in topics}
        if clock:
            types["/clock"] = "rosgraph_msgs/msg/Clock"
        started.append(Listener(domain_id, types))
        return started[-1], domain_id

    yield start
    for listener in started:
        listener.close()


def play(listener: Listener, domain_id: int, *args: str, expected: dict[str, int]):
    """Run a replay to its end while `listener` spins; returns (exit code, stderr). Waits
    until the process has exited and `expected` message counts arrived (at most 1 s more)."""
    replay = ChildProcess(cli_command("replay", *args), domain_id)
    try:
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        exited_at = None
        while time.monotonic() < deadline:
            listener.spin_once()
            if exited_at is None and replay.process.poll() is not None:
                exited_at = time.monotonic()
            complete = all(len(listener.arrivals[t]) >= n for t, n in expected.items())
            if exited_at is not None and (complete or time.monotonic() > exited_at + 1.0):
                break
        code = replay.finish()
    finally:
        replay.kill()
    return code, replay.stderr


def assert_replayed_unchanged(listener: Listener, bag, topics, start_ns: int = 0) -> None:
    """Every topic got exactly the bag's messages from `start_ns` on, bytes and order."""
    for topic in topics:
        recorded = [data for log_time, data in bag.raw[topic] if log_time >= start_ns]
        received = [data for _, data in listener.arrivals[topic]]
        assert len(received) == len(recorded), topic
        assert received == recorded, topic


def timing_errors_us(listener: Listener, bag, topics) -> list[float]:
    """|(arrival - first arrival) - (log time - first log time)| of every message (µs)."""
    errors = []
    for topic in topics:
        log_times = [log_time for log_time, _ in bag.raw[topic]]
        arrivals = [arrival for arrival, _ in listener.arrivals[topic]]
        errors += [abs((arrival - arrivals[0]) - (log_time - log_times[0])) / 1e3
                   for arrival, log_time in zip(arrivals, log_times, strict=True)]
    return errors


def describe(errors_us: list[float]) -> str:
    ordered = sorted(errors_us)
    p99 = ordered[min(len(ordered) - 1, round(0.99 * len(ordered)))]
    return (f"median {statistics.median(ordered):.0f} µs, mean {statistics.fmean(ordered):.0f} "
            f"µs, p99 {p99:.0f} µs, max {ordered[-1]:.0f} µs")


def test_replay_republishes_every_message_with_the_recorded_timing(bag, listen):
    """The median message within 1 ms of its recorded timing: a player late or early by
    more, or at the wrong rate, fails; a VM that stops every process for tens of ms now and
    then delays the messages of those moments (they show in the mean and p99) but not the
    median."""
    listener, domain_id = listen(TIMED_TOPICS)
    expected = {topic: len(bag.raw[topic]) for topic in TIMED_TOPICS}
    attempts = []
    for _ in range(TIMING_ATTEMPTS):
        listener.clear()
        code, stderr = play(listener, domain_id, str(bag.path), "--topics", *TIMED_TOPICS,
                            *WAIT, expected=expected)
        assert code == 0, stderr
        assert_replayed_unchanged(listener, bag, TIMED_TOPICS)
        errors = timing_errors_us(listener, bag, TIMED_TOPICS)
        attempts.append((statistics.median(errors), describe(errors)))
        assert f"{sum(expected.values())} messages published" in stderr
        if attempts[-1][0] < MAX_MEDIAN_ERROR_US:
            break
    print("replay timing error per attempt:", "; ".join(text for _, text in attempts))
    assert min(median for median, _ in attempts) < MAX_MEDIAN_ERROR_US, attempts


def test_replay_of_the_whole_bag_delivers_every_topic(bag, listen):
    listener, domain_id = listen(list(bag.raw))
    code, stderr = play(listener, domain_id, str(bag.path), *WAIT,
                        expected={topic: len(messages) for topic, messages in bag.raw.items()})
    assert code == 0, stderr
    assert_replayed_unchanged(listener, bag, bag.raw)
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1].startswith(
        f"[replay] finished: {sum(map(len, bag.raw.values()))} messages published on "
        f"{len(bag.raw)} topics")


def test_rate_two_halves_the_span_and_topics_limits_what_is_played(bag, listen):
    played, other = (JOINTS, TORQUE), "/clutch/slip"
    listener, domain_id = listen((*played, other))
    spans = []
    for _ in range(TIMING_ATTEMPTS):
        listener.clear()
        code, stderr = play(listener, domain_id, str(bag.path), "--rate", "2", "--topics",
                            *played, *WAIT, expected={t: len(bag.raw[t]) for t in played})
        assert code == 0, stderr
        assert_replayed_unchanged(listener, bag, played)
        assert listener.arrivals[other] == []
        ratios = []
        for topic in played:
            arrivals = listener.arrivals[topic]
            recorded = bag.raw[topic][-1][0] - bag.raw[topic][0][0]
            ratios.append((arrivals[-1][0] - arrivals[0][0]) / recorded)
        spans.append(ratios)
        if all(abs(ratio - 0.5) <= 0.05 for ratio in ratios):
            break
    print("--rate 2: arrival span / recorded span per attempt:", spans)
    assert any(all(abs(ratio - 0.5) <= 0.05 for ratio in ratios) for ratios in spans), spans


def test_clock_follows_the_log_time_at_messages_and_at_100_hz(bag, listen):
    listener, domain_id = listen((FORCE,), clock=True)
    code, stderr = play(listener, domain_id, str(bag.path), "--clock", "--topics", FORCE,
                        *WAIT, expected={FORCE: len(bag.raw[FORCE])})
    assert code == 0, stderr
    assert_replayed_unchanged(listener, bag, (FORCE,))
    clocks = []
    for _, data in listener.arrivals["/clock"]:
        stamp = deserialize_message(data, Clock).clock
        clocks.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
    assert clocks == sorted(clocks)
    force_times = {log_time for log_time, _ in bag.raw[FORCE]}
    ticks = {k * 10_000_000 for k in range(1, 11)}  # the gap from 0 to 0.101 s
    # /clock is not waited for: its very first message may precede the subscriber's match
    assert (force_times - {0}) | ticks <= set(clocks) <= force_times | ticks
    assert clocks[-1] == max(force_times) == 300_000_000


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda sig: sig.name)
def test_signal_stops_a_looping_replay_cleanly(bag, listen, sig):
    listener, domain_id = listen((JOINTS,), clock=True)
    start_ns = 250_000_000
    per_pass = sum(1 for log_time, _ in bag.raw[JOINTS] if log_time >= start_ns)
    replay = ChildProcess(cli_command("replay", str(bag.path), "--loop", "--clock",
                                      "--start-offset", "0.25", "--topics", JOINTS, *WAIT),
                          domain_id)
    try:
        deadline = time.monotonic() + PROCESS_TIMEOUT_S
        while len(listener.arrivals[JOINTS]) < per_pass + 20:  # into the second pass
            assert time.monotonic() < deadline, "no second pass within the timeout"
            if replay.process.poll() is not None:
                pytest.fail(f"replay exited with {replay.finish()}: {replay.stderr}")
            listener.spin_once()
        replay.process.send_signal(sig)
        code = replay.finish()  # killed, and the test failed, if it ignores the signal
    finally:
        replay.kill()
    assert code == 0, replay.stderr
    line = replay.stderr.strip().splitlines()[-1]
    assert line.startswith(f"[replay] stopped by {sig.name} at "), replay.stderr
    assert "messages published" in line and "Traceback" not in replay.stderr
    received = [data for _, data in listener.arrivals[JOINTS]]
    recorded = [data for log_time, data in bag.raw[JOINTS] if log_time >= start_ns]
    compared = min(len(received), 2 * per_pass)  # from the offset, then again from there
    assert received[:compared] == (recorded * 2)[:compared]
    clocks = [(c.sec * 1_000_000_000 + c.nanosec) for c in
              (deserialize_message(data, Clock).clock for _, data in listener.arrivals["/clock"])]
    assert clocks and all(start_ns <= c <= 500_000_000 for c in clocks)
    assert all(b >= a or b == start_ns for a, b in itertools.pairwise(clocks))  # back at a pass


@pytest.mark.parametrize(("args", "message"), [
    (("--topics", "/clutch/nope"), "no messages on /clutch/nope (topics in the bag: "),
    (("--start-offset", "9"), "--start-offset 9 s is beyond its end (0.5 s)"),
    (("--rate", "0"), "--rate must be a number greater than 0"),
])
def test_bad_options_are_one_line_errors(bag, args, message):
    result = run_cli("replay", str(bag.path), *args, timeout_s=60)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert message in result.stderr and result.stderr.startswith("clutch-sim replay: error: ")


def test_missing_or_damaged_bag_is_a_one_line_error(tmp_path):
    result = run_cli("replay", str(tmp_path / "nope"), timeout_s=60)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip() == f"clutch-sim replay: error: bag {tmp_path / 'nope'}: " \
                                    "no such directory"
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "damaged_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    result = run_cli("replay", str(damaged), timeout_s=60)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "cannot read" in result.stderr


def test_schedule_merges_topics_in_log_time_order_from_the_offset(bag):
    schedule = load_schedule(bag.path, ["clutch/normal_force", JOINTS], start_offset_s=0.2995)
    assert [name for name, _ in schedule.topics] == [FORCE, JOINTS]  # as first in the bag
    assert schedule.start_ns == 299_500_000 and schedule.duration_s == 0.5
    messages = list(schedule.messages())
    log_times = [log_time for log_time, _, _ in messages]
    assert log_times == sorted(log_times)
    assert log_times[:4] == [300_000_000] * 2 + [301_000_000, 302_000_000]
    assert [topic for _, topic, _ in messages[:3]] == [0, 1, 1]  # same log time: as recorded
    assert len(messages) == 1 + 201  # normal_force at 0.3 s, joints 0.3 ... 0.5 s
    assert [data for _, topic, data in messages if topic == 1] == \
        [data for log_time, data in bag.raw[JOINTS] if log_time >= 299_500_000]
    assert schedule.first_message == messages[0][1:]
    assert pass_span(log_times).loop_period_ns == 200_000_000 + 1_000_000  # span + interval
    single = load_schedule(bag.path, ["/clutch/shift_force"])
    assert [log_time for log_time, _, _ in single.messages()] == [0]
    assert pass_span([0]).loop_period_ns == 1_000_000_000
    with pytest.raises(BagError, match="no messages on /clutch/shift_force from"):
        load_schedule(bag.path, ["/clutch/shift_force"], start_offset_s=0.1)


def pass_span(log_times: list[int]) -> PassSpan:
    """The span of a pass that played messages at `log_times` (in order)."""
    span = PassSpan()
    for log_time in dict.fromkeys(log_times):  # each distinct log time once, as the player
        span.add(log_time)
    return span


def test_a_hydraulic_clutchs_bag_replays_its_actuator_and_ground_truth_topics(tmp_path, listen):
    hydraulic = CONFIG / "actuators"
    result = run_cli("simulate", "--params", str(hydraulic / "hydraulic_wet_clutch.yaml"),
                     "--scenario", str(hydraulic / "scenarios" / "hydraulic_fill_and_ramp.yaml"),
                     "--record", str(tmp_path / "bag"), timeout_s=60)
    assert result.returncode == 0, result.stderr
    # The scenario commands pressures only: nothing was fed the refused normal_force.
    assert load_run(tmp_path / "bag").rejected_commands == {}
    recorded = read_bag(tmp_path / "bag", keep_raw=True)
    assert {"/clutch/actuator_position", "/clutch/actuator_pressure",
            "/clutch/clutch_sim/truth/kiss_point", "/clutch/clutch_sim/truth/kiss_pressure",
            "/clutch/clutch_sim/truth/wear"} <= set(recorded.raw)
    listener, domain_id = listen(list(recorded.raw), of=recorded)
    # A quarter of the speed: the in-test listener takes 18 topics at 1 kHz in Python, and a
    # reliable publisher keeps only its last 1000 messages for a reader that lags behind.
    code, stderr = play(listener, domain_id, str(recorded.path), "--rate", "0.25", *WAIT,
                        expected={topic: len(messages)
                                  for topic, messages in recorded.raw.items()})
    assert code == 0, stderr
    assert_replayed_unchanged(listener, recorded, recorded.raw)
