"""Play a recorded bag back onto its ROS topics with the recorded timing, like `ros2 bag
play` (`clutch-sim replay`).

The recorded CDR bytes are published as they are (no decoding). Every message is due at
``start_wall + (log_time - start_log_time) / rate`` on the steady clock
(``time.monotonic_ns``): an absolute schedule, so lateness never accumulates. The player
sleeps until shortly before a message is due and spin-waits the rest, which keeps it within
tens of microseconds of the schedule on an idle machine. Messages with the same log time go
out back to back, in the order the topics first appear in the bag.

Publishers are reliable with depth 1000: a subscriber stalled for up to a second (a loaded
VM stops processes for tens of ms) loses nothing of a 1 kHz topic. Before playing, the
player waits (at most ``--wait-for-subscribers`` seconds) until every topic has a
subscriber, so a recorder that is already running gets the first messages too; at the end
it waits up to 0.25 s until they have all been acknowledged. With ``--clock`` it publishes
/clock (rosgraph_msgs/Clock) with the bag's log time at every message and every 10 ms of
wall time in between.

All times are integers in nanoseconds unless a name says otherwise (``_s``: seconds).
"""

import gc
import importlib
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.bag import BagError
from clutch_sim.bag.reader import read_bag
from clutch_sim.sim_time import NS_PER_S, split_ns, to_ns, to_s

NODE_NAME = "clutch_sim_replay"
CLOCK_TOPIC = "/clock"
CLOCK_PERIOD_NS = 10_000_000
"""/clock is published every 10 ms of wall time (100 Hz), and at every message's log time."""
SPIN_NS = 200_000
"""The last 200 µs before a message is due are spin-waited, not slept."""
PROGRESS_PERIOD_NS = 250_000_000
"""The progress line is redrawn at most every 250 ms (4 Hz)."""
MATCH_POLL_S = 0.01
"""Poll period (s) while waiting for subscribers to match."""
SETTLE_S = 0.1
"""After every publisher has matched, wait this long (s) before the first message, so the
subscribers' side of each reliable connection has matched too (a sample sent before that is
dropped by the subscriber and may be gone before it asks again)."""
WARM_UP_TOPIC = "~/_warm_up"
"""A hidden topic (ignored by `ros2 topic list` and `ros2 bag record -a`) on which the
publish path runs before playback: a process's first publishes cost 0.1-0.5 ms more than
later ones (code paged in, buffers allocated), which would make the first messages late
against the rest."""
FLUSH_TIMEOUT_S = 0.25
"""At the end, keep the publishers at most this long (s) until subscribers have acknowledged
everything: enough for what is still in flight on this host to be taken, though Fast DDS
subscribers acknowledge only on the writer's heartbeat, which can take ~3 s."""
REPLAY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


@dataclass
class Schedule:
    """What to play: the selected topics and their messages merged in playback order.

    ``log_times[i]`` (ns, bag log time), ``topic_index[i]`` (into ``topics``) and ``data[i]``
    (CDR bytes) describe message ``i``; only messages at or after ``start_ns`` are kept.
    """

    bag_dir: Path
    topics: list[tuple[str, str]]  # (topic name, "pkg/msg/Name")
    bag_start_ns: int  # log time of the bag's first message (all topics)
    bag_end_ns: int  # log time of the bag's last message (all topics)
    start_ns: int  # playback starts at this log time: bag_start_ns + start offset
    log_times: list[int] = field(default_factory=list)
    topic_index: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)

    @property
    def loop_period_ns(self) -> int:
        """Log time from one pass's start to the next's with --loop: the span of the played
        messages plus the mean interval between their distinct log times, so the first
        message follows the last as the messages follow each other; 1 s if they all share
        one log time."""
        if not self.log_times:
            return NS_PER_S
        span = self.log_times[-1] - self.log_times[0]
        distinct = len(set(self.log_times))
        if distinct < 2:
            return NS_PER_S
        return span + round(span / (distinct - 1))

    @property
    def duration_s(self) -> float:
        """Length of the whole bag (s of log time)."""
        return to_s(self.bag_end_ns - self.bag_start_ns)

    def position_s(self, log_time_ns: int) -> float:
        """Where `log_time_ns` lies in the bag (s since its first message)."""
        return to_s(log_time_ns - self.bag_start_ns)


def load_schedule(bag_dir: str | Path, topics: list[str] | None = None,
                  start_offset_s: float = 0.0) -> Schedule:
    """Read a bag into a playback schedule.

    :param bag_dir: the rosbag2 directory.
    :param topics: only these topics (absolute names; a missing leading ``/`` is added);
        ``None`` for all topics with messages.
    :param start_offset_s: skip the first seconds (s of log time) of the bag.
    :raises BagError: the bag is missing or damaged, has no messages, a topic in `topics`
        has no messages in it, or nothing is left to play after the offset.
    """
    wanted = None if topics is None else list(dict.fromkeys(
        name if name.startswith("/") else "/" + name for name in topics))
    everything = read_bag(bag_dir, keep_raw=True)  # all topics: the bag's span and its names
    if not everything.raw:
        raise BagError(f"bag {bag_dir}: holds no messages")
    missing = [name for name in wanted or () if name not in everything.raw]
    if missing:
        raise BagError(f"bag {bag_dir}: no messages on {', '.join(missing)} (topics in the "
                       f"bag: {' '.join(sorted(everything.raw))})")
    bag_start = min(log_time for messages in everything.raw.values() for log_time, _ in messages)
    bag_end = max(log_time for messages in everything.raw.values() for log_time, _ in messages)
    start = bag_start + to_ns(start_offset_s)
    if start > bag_end:
        raise BagError(f"bag {bag_dir}: --start-offset {start_offset_s:g} s is beyond its end "
                       f"({to_s(bag_end - bag_start):g} s)")
    names = [name for name in everything.raw  # in the order the topics first appear
             if wanted is None or name in wanted]
    schedule = Schedule(Path(bag_dir), [(name, everything.types[name]) for name in names],
                        bag_start, bag_end, start)
    merged = [(log_time, index, data) for index, name in enumerate(names)
              for log_time, data in everything.raw[name] if log_time >= start]
    if not merged:
        raise BagError(f"bag {bag_dir}: no messages on {', '.join(names)} from "
                       f"--start-offset {start_offset_s:g} s on")
    merged.sort(key=lambda entry: (entry[0], entry[1]))  # stable: write order within a topic
    schedule.log_times = [entry[0] for entry in merged]
    schedule.topic_index = [entry[1] for entry in merged]
    schedule.data = [entry[2] for entry in merged]
    return schedule


def message_class(type_name: str):
    """The Python message class of a ROS type name such as ``std_msgs/msg/Float64``.

    :raises ValueError: the name is malformed or its package is not installed.
    """
    package, kind, name = (type_name.split("/") + ["", ""])[:3]
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError, ValueError):
        raise ValueError(f"message type {type_name!r} is not installed") from None


class Stop(BaseException):
    """Raised by the SIGINT/SIGTERM handler to unwind playback wherever it is (a
    BaseException, like KeyboardInterrupt, so no ``except Exception`` swallows it)."""


class StopSignals:
    """SIGINT and SIGTERM stop the replay: the first one raises `Stop` in the main thread
    (interrupting a sleep at once). After `disarm` signals are only noted, so cleanup is not
    cut short."""

    def __init__(self):
        self.signal_name = ""  # the first SIGINT/SIGTERM received
        self._armed = True
        self._previous = {}

    def __enter__(self):
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        return False

    def disarm(self) -> None:
        self._armed = False

    def _handle(self, signum, _frame):
        self.signal_name = self.signal_name or signal.Signals(signum).name
        if self._armed:
            self._armed = False
            raise Stop


class Progress:
    """A single updating line on stderr, ``[replay] 12.3 / 60.0 s  (20.5 %)``, redrawn at
    most every `PROGRESS_PERIOD_NS` and only when stderr is a terminal; `finish` always
    writes a final line. `schedule` is set once the bag is read."""

    def __init__(self, loop: bool, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self.schedule: Schedule | None = None
        self.loop = loop
        self._next_draw_ns = 0
        self._width = 0  # characters of the line drawn last (0: none open)

    def note(self, text: str) -> None:
        """Show `text` in the updating line (on a terminal only)."""
        if self.enabled:
            self.stream.write("\r" + text.ljust(self._width))
            self.stream.flush()
            self._width = len(text)

    def end_line(self) -> None:
        """Close an open updating line, so what is written next starts on its own line."""
        if self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0

    def update(self, log_time_ns: int, pass_number: int, now_ns: int) -> None:
        """Redraw if due; `log_time_ns` is the last published message's log time."""
        if self.enabled and now_ns >= self._next_draw_ns:
            self._next_draw_ns = now_ns + PROGRESS_PERIOD_NS
            self._draw(log_time_ns, pass_number)

    def _draw(self, log_time_ns: int, pass_number: int) -> None:
        position = self.schedule.position_s(log_time_ns)
        total = self.schedule.duration_s
        percent = 100.0 * position / total if total > 0 else 100.0
        text = f"[replay] {position:.1f} / {total:.1f} s  ({percent:.1f} %)"
        self.note(text + (f"  loop {pass_number}" if self.loop else ""))

    def finish(self, line: str, log_time_ns: int | None = None, pass_number: int = 1) -> None:
        """Draw the state at `log_time_ns` (on a terminal), then write `line`, always."""
        if log_time_ns is not None and self.schedule is not None:
            self._draw(log_time_ns, pass_number)
        self.end_line()
        self.stream.write(line + "\n")
        self.stream.flush()


class Player:
    """Publishes a `Schedule` on its topics (reliable, depth 1000) and optionally /clock."""

    def __init__(self, node: Node, schedule: Schedule, rate: float, clock: bool,
                 progress: Progress):
        self.schedule = schedule
        self.rate = rate
        self.progress = progress
        self.publishers = []
        for name, type_name in schedule.topics:
            try:
                kind = message_class(type_name)
            except ValueError as error:
                raise BagError(f"bag {schedule.bag_dir}: cannot replay {name}: {error}") from None
            self.publishers.append(node.create_publisher(kind, name, REPLAY_QOS))
        self.clock = node.create_publisher(Clock, CLOCK_TOPIC, REPLAY_QOS) if clock else None
        self._warm_up = node.create_publisher(self.publishers[schedule.topic_index[0]].msg_type,
                                              WARM_UP_TOPIC, REPLAY_QOS)
        self.published = 0  # messages, not counting /clock
        self.position_ns = schedule.start_ns  # log time of the last published message
        self.pass_number = 1

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Wait until every topic's publisher has a matched subscriber (not /clock), at
        most `timeout_s` seconds, then `SETTLE_S` more; returns whether all matched."""
        if timeout_s <= 0:
            return False
        deadline = time.monotonic() + timeout_s
        while not all(publisher.get_subscription_count() for publisher in self.publishers):
            if time.monotonic() >= deadline:
                return False
            time.sleep(MATCH_POLL_S)
        time.sleep(SETTLE_S)
        return True

    def flush(self, timeout_s: float) -> bool:
        """Wait at most `timeout_s` seconds in all until every matched subscriber has
        acknowledged every message (reliable QoS); returns whether they all did. Messages
        still in flight when the process exits would otherwise be lost."""
        deadline = time.monotonic_ns() + round(timeout_s * 1e9)
        publishers = self.publishers + ([self.clock] if self.clock is not None else [])
        for publisher in publishers:
            remaining = max(deadline - time.monotonic_ns(), 0)
            if not publisher.wait_for_all_acked(Duration(nanoseconds=remaining)):
                return False
        return True

    def play(self, loop: bool) -> None:
        """Play the schedule once, or over and over with `loop` (until a `Stop`). A pass
        starts `Schedule.loop_period_ns` (of log time) after the previous one started."""
        schedule = self.schedule
        for _ in range(3):
            self._warm_up.publish(schedule.data[0])
        if self.clock is not None:
            serialize_message(Clock())  # the typed path /clock messages take
        period_wall = round(schedule.loop_period_ns / self.rate)
        start_wall = time.monotonic_ns()
        while True:
            self._play_once(start_wall)
            if not loop:
                return
            start_wall += period_wall
            self.pass_number += 1

    def _play_once(self, start_wall: int) -> None:
        """One pass; message i is due at start_wall + (log_time - start_ns) / rate."""
        schedule, rate = self.schedule, self.rate
        log_times, topic_index, data = schedule.log_times, schedule.topic_index, schedule.data
        publishers, start_log = self.publishers, schedule.start_ns
        next_tick = start_wall  # wall time of the next 100 Hz /clock tick
        count = len(log_times)
        i = 0
        while i < count:
            log_time = log_times[i]
            due = start_wall + round((log_time - start_log) / rate)
            if self.clock is not None:
                while next_tick < due:  # ticks in the gap before this message
                    if next_tick + CLOCK_PERIOD_NS > time.monotonic_ns():  # not stale
                        self._wait_until(next_tick)
                        self._publish_clock(start_log + round((next_tick - start_wall) * rate))
                    next_tick += CLOCK_PERIOD_NS
                self._wait_until(due)
                self._publish_clock(log_time)
                while next_tick <= due:  # this message's /clock stands for that tick
                    next_tick += CLOCK_PERIOD_NS
            else:
                self._wait_until(due)
            while i < count and log_times[i] == log_time:  # same log time: back to back
                publishers[topic_index[i]].publish(data[i])
                i += 1
                self.published += 1
            self.position_ns = log_time
            self.progress.update(log_time, self.pass_number, time.monotonic_ns())

    def _wait_until(self, due_ns: int) -> None:
        """Sleep until `SPIN_NS` before `due_ns` (steady clock), then spin-wait to it."""
        while True:
            remaining = due_ns - time.monotonic_ns()
            if remaining <= 0:
                return
            if remaining > SPIN_NS:
                time.sleep(min(remaining - SPIN_NS, PROGRESS_PERIOD_NS) / 1e9)
                self.progress.update(self.position_ns, self.pass_number, time.monotonic_ns())

    def _publish_clock(self, log_time_ns: int) -> None:
        seconds, nanoseconds = split_ns(log_time_ns)
        self.clock.publish(Clock(clock=Time(sec=seconds, nanosec=nanoseconds)))


def play_bag(bag_dir: str, *, rate: float, loop: bool, topics: list[str] | None,
             clock: bool, start_offset_s: float, wait_for_subscribers_s: float) -> int:
    """Play a bag back onto its topics (`clutch-sim replay`); returns the exit code (0 also
    when stopped by a signal)."""
    progress = Progress(loop)
    with StopSignals() as signals:
        node = player = None
        finished = False
        context = rclpy.Context()
        try:
            progress.note(f"[replay] reading {bag_dir} ...")
            schedule = load_schedule(bag_dir, topics, start_offset_s)
            progress.schedule = schedule
            gc.collect()
            gc.freeze()  # the schedule is long-lived: keep collections during playback short
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            node = Node(NODE_NAME, context=context, start_parameter_services=False)
            player = Player(node, schedule, rate, clock, progress)
            player.wait_for_subscribers(wait_for_subscribers_s)
            started = time.monotonic()
            player.play(loop)
            elapsed = time.monotonic() - started
            player.flush(FLUSH_TIMEOUT_S)
            finished = True
        except Stop:
            pass
        except BaseException:
            progress.end_line()  # the CLI prints an error on a line of its own
            raise
        finally:
            signals.disarm()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    if finished:
        progress.finish(f"[replay] finished: {player.published} messages published on "
                        f"{len(schedule.topics)} topics, {schedule.duration_s:.3f} s of bag "
                        f"in {elapsed:.3f} s", player.position_ns, player.pass_number)
    elif player is None:
        progress.finish(f"[replay] stopped by {signals.signal_name} before playback started")
    else:
        progress.finish(f"[replay] stopped by {signals.signal_name} at "
                        f"{schedule.position_s(player.position_ns):.3f} / "
                        f"{schedule.duration_s:.3f} s: {player.published} messages published",
                        player.position_ns, player.pass_number)
    return 0
