"""Play a recorded bag back onto its ROS topics with the recorded timing, like `ros2 bag
play` (`clutch-sim replay`).

The recorded CDR bytes are published as they are (no decoding). Every message is due at
``start_wall + (log_time - start_log_time) / rate`` on the steady clock
(``time.monotonic_ns``): an absolute schedule, so lateness never accumulates. The player
sleeps until shortly before a message is due and spin-waits the rest, which keeps it within
tens of microseconds of the schedule on an idle machine. Messages with the same log time go
out back to back, in the order they were recorded.

The bag is streamed: a thread of its own reads it chunk by chunk (`BagStream`) a bounded
number of messages ahead of playback, so memory does not grow with the bag's length and
reading holds up no message. A progress bar over the bag's seconds shows on stderr when it
is a terminal (not with ``--quiet``); a line at the end says what was published.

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
import itertools
import operator
import queue
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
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
from clutch_sim.bag.stream import BagStream
from clutch_sim.sim_time import NS_PER_S, split_ns, to_ns, to_s
from msg_adapters.cli.progress import ProgressBar

NODE_NAME = "clutch_sim_replay"
CLOCK_TOPIC = "/clock"
CLOCK_PERIOD_NS = 10_000_000
"""/clock is published every 10 ms of wall time (100 Hz), and at every message's log time."""
SPIN_NS = 200_000
"""The last 200 µs before a message is due are spin-waited, not slept."""
READ_AHEAD_MESSAGES = 65_536
"""Messages read from the bag ahead of playback at most: more than a second's worth at
the rate a player publishes (tens of thousands a second), a few MB."""
READ_BLOCK_MESSAGES = 1024
"""Messages handed from the read-ahead thread to the player at a time."""
READ_AHEAD_POLL_S = 0.05
"""While the read-ahead is full, its thread looks this often (s) whether playback ended."""
SWITCH_INTERVAL_S = 100e-6
"""During playback the read-ahead thread hands the interpreter back to the player within
this (s; Python's default is 5 ms) when a message is due."""
MATCH_POLL_S = 0.01
"""Poll period (s) while waiting for subscribers to match."""
SETTLE_S = 0.1
"""After every publisher has matched, wait at least this long (s), and as long again as the
matching took, at most MAX_SETTLE_S, before the first message, so the subscribers' side of
each reliable connection has matched too (a sample sent before that is dropped by the
subscriber and may be gone before it asks again; on a loaded machine both sides' discovery
is slow alike: 0.1 s lost the only message of a topic in a CI run)."""
MAX_SETTLE_S = 1.0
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
    """What to play: the selected topics of a bag from a log time on. The messages are read
    from the bag as they are played (`messages`), never held all at once."""

    stream: BagStream
    topics: list[tuple[str, str]]  # (topic name, "pkg/msg/Name"), in the bag's channel order
    start_ns: int  # playback starts at this log time: the bag's start + the start offset

    @property
    def bag_dir(self) -> Path:
        return self.stream.bag_dir

    @property
    def duration_s(self) -> float:
        """Length of the whole bag (s of log time, all topics)."""
        return to_s(self.stream.end_ns - self.stream.start_ns)

    @property
    def played_s(self) -> float:
        """Log time (s) from the playback's start to the bag's end."""
        return to_s(self.stream.end_ns - self.start_ns)

    def position_s(self, log_time_ns: int) -> float:
        """Where `log_time_ns` lies in the bag (s since its first message)."""
        return to_s(log_time_ns - self.stream.start_ns)

    @cached_property
    def first_message(self) -> tuple[int, bytes] | None:
        """(topic index, CDR bytes) of the first message played; None if there is none."""
        first = next(self.messages(), None)
        return None if first is None else first[1:]

    def messages(self) -> Iterator[tuple[int, int, bytes]]:
        """(log time, topic index into `topics`, CDR bytes) of every message played, in
        log-time order, those with the same log time in the order they were recorded."""
        index = {name: number for number, (name, _) in enumerate(self.topics)}
        for topic, log_time, data in self.stream.raw_messages(index, self.start_ns):
            yield log_time, index[topic], data


@dataclass
class PassSpan:
    """The log times one pass played: the first, the last and how many distinct ones
    (`add` them in order, each once)."""

    first_ns: int = 0
    last_ns: int = 0
    distinct: int = 0

    def add(self, log_time_ns: int) -> None:
        if not self.distinct:
            self.first_ns = log_time_ns
        self.last_ns = log_time_ns
        self.distinct += 1

    @property
    def loop_period_ns(self) -> int:
        """Log time from one pass's start to the next's with --loop: the span of the played
        messages plus the mean interval between their distinct log times, so the first
        message follows the last as the messages follow each other; 1 s if they all share
        one log time."""
        if self.distinct < 2:
            return NS_PER_S
        span = self.last_ns - self.first_ns
        return span + round(span / (self.distinct - 1))


def load_schedule(bag_dir: str | Path, topics: list[str] | None = None,
                  start_offset_s: float = 0.0) -> Schedule:
    """Open a bag for playback (its summary and first message only).

    :param bag_dir: the rosbag2 directory.
    :param topics: only these topics (absolute names; a missing leading ``/`` is added);
        ``None`` for all topics with messages.
    :param start_offset_s: skip the first seconds (s of log time) of the bag.
    :raises BagError: the bag is missing or damaged, has no messages, a topic in `topics`
        has no messages in it, or nothing is left to play after the offset.
    """
    stream = BagStream(bag_dir)
    recorded = [name for name in stream.topics if stream.message_counts[name]]
    if not recorded:
        raise BagError(f"bag {bag_dir}: holds no messages")
    wanted = recorded if topics is None else list(dict.fromkeys(
        name if name.startswith("/") else "/" + name for name in topics))
    missing = [name for name in wanted if name not in recorded]
    if missing:
        raise BagError(f"bag {bag_dir}: no messages on {', '.join(missing)} (topics in the "
                       f"bag: {' '.join(sorted(recorded))})")
    start = stream.start_ns + to_ns(start_offset_s)
    if start > stream.end_ns:
        raise BagError(f"bag {bag_dir}: --start-offset {start_offset_s:g} s is beyond its end "
                       f"({to_s(stream.end_ns - stream.start_ns):g} s)")
    names = [name for name in recorded if name in wanted]
    schedule = Schedule(stream, [(name, stream.topics[name]) for name in names], start)
    if schedule.first_message is None:
        raise BagError(f"bag {bag_dir}: no messages on {', '.join(names)} from "
                       f"--start-offset {start_offset_s:g} s on")
    return schedule


class ReadAhead:
    """The messages of one pass after another (`passes` of them), read from the bag in a
    thread of its own up to `READ_AHEAD_MESSAGES` ahead of playback: the bag is read a
    batch of chunks at a time, which holds up whoever reads it for a few hundred ms, and
    that must not be the player (the parts of it that keep the interpreter, tens of ms a
    batch, still delay a message due then). Errors in reading come out of
    `pass_messages`."""

    def __init__(self, schedule: Schedule, passes: int | None):
        self._queue = queue.Queue(maxsize=READ_AHEAD_MESSAGES // READ_BLOCK_MESSAGES)
        self._stopped = threading.Event()
        self._full = threading.Event()  # set once read ahead as far as it goes
        self._thread = threading.Thread(target=self._read, args=(schedule, passes),
                                        name="replay read-ahead", daemon=True)
        self._thread.start()

    def wait_until_full(self) -> None:
        """Until the thread has read as far ahead as it may (or to the end of a pass): from
        then on it only tops up what the player takes."""
        self._full.wait()

    def pass_messages(self) -> Iterator[tuple[int, int, bytes]]:
        """The next pass's messages, as `Schedule.messages`."""
        while (block := self._queue.get()) is not _PASS_END:
            if isinstance(block, BaseException):
                raise block
            yield from block

    def close(self) -> None:
        self._stopped.set()
        self._thread.join()

    def _read(self, schedule: Schedule, passes: int | None) -> None:
        try:
            for _ in itertools.repeat(None) if passes is None else range(passes):
                messages = schedule.messages()
                while block := list(itertools.islice(messages, READ_BLOCK_MESSAGES)):
                    self._put(block)
                self._put(_PASS_END)
        except _ReadAheadStopped:
            pass
        except BaseException as error:  # handed to the player, which reports it
            self._put(error)

    def _put(self, item) -> None:
        """Queue `item` once there is room; raise _ReadAheadStopped once closed."""
        while not self._stopped.is_set():
            try:
                self._queue.put(item, timeout=READ_AHEAD_POLL_S)
            except queue.Full:
                continue
            if item is _PASS_END or isinstance(item, BaseException) or self._queue.full():
                self._full.set()
            return
        raise _ReadAheadStopped


class _ReadAheadStopped(Exception):
    """The read-ahead thread is to end: playback has."""


_PASS_END = object()
"""In the read-ahead queue: the end of a pass."""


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


class Player:
    """Publishes a `Schedule` on its topics (reliable, depth 1000) and optionally /clock."""

    def __init__(self, node: Node, schedule: Schedule, rate: float, clock: bool,
                 progress: ProgressBar):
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
        first_topic, _ = schedule.first_message
        self._warm_up = node.create_publisher(self.publishers[first_topic].msg_type,
                                              WARM_UP_TOPIC, REPLAY_QOS)
        self.published = 0  # messages, not counting /clock
        self.position_ns = schedule.start_ns  # log time of the last published message
        self.pass_number = 1

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Wait until every topic's publisher has a matched subscriber (not /clock), at
        most `timeout_s` seconds, then settle (SETTLE_S); returns whether all matched."""
        if timeout_s <= 0:
            return False
        start = time.monotonic()
        while not all(publisher.get_subscription_count() for publisher in self.publishers):
            if time.monotonic() >= start + timeout_s:
                return False
            time.sleep(MATCH_POLL_S)
        time.sleep(min(MAX_SETTLE_S, max(SETTLE_S, time.monotonic() - start)))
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
        starts `PassSpan.loop_period_ns` (of log time, that of the first pass) after the
        previous one started."""
        _, first_data = self.schedule.first_message
        for _ in range(3):
            self._warm_up.publish(first_data)
        if self.clock is not None:
            serialize_message(Clock())  # the typed path /clock messages take
        read_ahead = ReadAhead(self.schedule, None if loop else 1)
        switch_interval_s = sys.getswitchinterval()
        try:
            read_ahead.wait_until_full()  # the clock starts with the reader at rest
            sys.setswitchinterval(SWITCH_INTERVAL_S)
            start_wall = time.monotonic_ns()
            span = self._play_once(start_wall, read_ahead.pass_messages())
            period_wall = round(span.loop_period_ns / self.rate)
            while loop:
                start_wall += period_wall
                self.pass_number += 1
                self.progress.restart(f"replay, pass {self.pass_number}")
                self._play_once(start_wall, read_ahead.pass_messages())
        finally:
            sys.setswitchinterval(switch_interval_s)
            read_ahead.close()

    def _play_once(self, start_wall: int, messages: Iterator[tuple[int, int, bytes]]) -> PassSpan:
        """One pass; a message is due at start_wall + (log_time - start_ns) / rate."""
        rate, publishers, start_log = self.rate, self.publishers, self.schedule.start_ns
        next_tick = start_wall  # wall time of the next 100 Hz /clock tick
        span = PassSpan()
        for log_time, same_time in itertools.groupby(messages, key=operator.itemgetter(0)):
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
            for _, topic_index, data in same_time:  # same log time: back to back
                publishers[topic_index].publish(data)
                self.published += 1
            self.position_ns = log_time
            span.add(log_time)
            self.progress.advance_to(to_s(log_time - start_log))
        return span

    @staticmethod
    def _wait_until(due_ns: int) -> None:
        """Sleep until `SPIN_NS` before `due_ns` (steady clock), then spin-wait to it."""
        while (remaining := due_ns - time.monotonic_ns()) > 0:
            if remaining > SPIN_NS:
                time.sleep((remaining - SPIN_NS) / 1e9)

    def _publish_clock(self, log_time_ns: int) -> None:
        seconds, nanoseconds = split_ns(log_time_ns)
        self.clock.publish(Clock(clock=Time(sec=seconds, nanosec=nanoseconds)))


def play_bag(bag_dir: str, *, rate: float, loop: bool, topics: list[str] | None,
             clock: bool, start_offset_s: float, wait_for_subscribers_s: float,
             quiet: bool) -> int:
    """Play a bag back onto its topics (`clutch-sim replay`), with a progress bar over the
    bag's seconds unless `quiet`; returns the exit code (0 also when stopped by a signal)."""
    with StopSignals() as signals:
        node = player = None
        finished = False
        context = rclpy.Context()
        try:
            schedule = load_schedule(bag_dir, topics, start_offset_s)
            gc.collect()
            gc.freeze()  # what is loaded by now lives to the end: keep collections short
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            node = Node(NODE_NAME, context=context, start_parameter_services=False)
            with ProgressBar(schedule.played_s, unit="s", description="replay",
                             quiet=quiet) as progress:
                player = Player(node, schedule, rate, clock, progress)
                player.wait_for_subscribers(wait_for_subscribers_s)
                started = time.monotonic()
                player.play(loop)
                elapsed = time.monotonic() - started
            player.flush(FLUSH_TIMEOUT_S)
            finished = True
        except Stop:
            pass
        finally:
            signals.disarm()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    if finished:
        _report(f"finished: {player.published} messages published on {len(schedule.topics)} "
                f"topics, {schedule.duration_s:.3f} s of bag in {elapsed:.3f} s")
    elif player is None:
        _report(f"stopped by {signals.signal_name} before playback started")
    else:
        _report(f"stopped by {signals.signal_name} at "
                f"{schedule.position_s(player.position_ns):.3f} / {schedule.duration_s:.3f} s: "
                f"{player.published} messages published")
    return 0


def _report(line: str) -> None:
    print(f"[replay] {line}", file=sys.stderr)
