#!/usr/bin/env python3
"""Bare rclpy baseline node for the clutch_sim timing benchmarks.

The node publishes the same 10 messages per tick as the clutch_sim product node
(1 ``sensor_msgs/JointState`` with 2 joints, 5 ``std_msgs/Float64``, 3 ``std_msgs/Bool``,
1 ``sensor_msgs/Temperature``; relative topic names), subscribes to the same 4
``std_msgs/Float64`` command topics and does no physics at all.  The latest ``normal_force``
command value is republished in ``applied_normal_force`` on the next tick, so that
``latency_probe.py --mode cmd`` can measure the command -> state latency baseline.

Timing schemes (``--scheme``):

* ``timer``: ``node.create_timer(period, cb, clock=Clock(clock_type=STEADY_TIME))``, driven by
  ``SingleThreadedExecutor.spin()`` (``--executor single``) or by an ``EventsExecutor.spin_once``
  loop (``--executor events``; ``EventsExecutor.spin()`` is broken in this build).
* ``loop``: hand-written loop on an absolute ``time.monotonic_ns()`` deadline grid:
  ``executor.spin_once(timeout)`` serves subscriptions until ``--guard-us`` before the deadline,
  ``time.sleep`` until ``--busy-us`` before it, busy-wait to the deadline, tick,
  ``deadline += period`` (never re-anchored; whole lost periods are skipped and counted).
* ``poll``: like ``loop`` but without an executor in the loop: sleep + busy-wait, and the
  command subscriptions are drained with ``take_message`` at each tick (research variant;
  services such as the parameter services are not served).  ``loop --drain-at-tick`` does
  both: the executor serves callbacks while waiting, and the commands that arrived during the
  guard window are taken at the tick.

The defaults are the recommended scheme (the one the product is compared against):
``--scheme loop --executor events --guard-us 300 --busy-us 300 --drain-at-tick
--timerslack-ns 1 --gc freeze --fifo-prio 50``: the EventsExecutor serves callbacks until
300 µs before the deadline, the last 300 µs are busy-waited, the commands that arrived in
that window are taken at the tick, and the tick thread runs in SCHED_FIFO 50.

Measurement (steady clock ``time.monotonic_ns``, measured at the start of each tick, after the
warm-up), counted by ``clutch_sim.run.loop_health.LoopHealth`` like the product node: period
deviation ``|t[k] - t[k-1] - period|`` over every tick, overruns (whole periods lost) and late
ticks (ticks that lost any); lateness ``t[k] - deadline[k]``, per-tick work time and CPU
(``resource.getrusage``, all threads, and ``time.thread_time``, main thread).  A JSON report is
written to stdout at exit (after ``--duration`` seconds or on SIGINT/SIGTERM).

Example, from the repository root (``--fifo-prio 0`` for normal scheduling)::

    ROS_DOMAIN_ID=62 python bench/bare_node.py --executor events --rate 1000 --duration 60
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import resource
import signal
import sys
import time
from array import array

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.run.loop_health import LoopHealth
from msg_adapters.scheduling import set_fifo_priority, set_timer_slack

#: Command topics (std_msgs/Float64) the product subscribes to; relative names (named after
#: the fields of ``clutch_sim.model.plant.Inputs``).
COMMAND_TOPICS = ("normal_force", "shift_force", "drive_torque", "load_torque")
#: State topics (std_msgs/Float64) published every tick; relative names.
FLOAT_TOPICS = ("clutch_torque", "slip", "applied_normal_force", "power", "shift_position")
#: State topics (std_msgs/Bool) published every tick; relative names.
BOOL_TOPICS = ("locked", "engaged", "faulted")
#: sensor_msgs/JointState topic (2 joints) published every tick.
JOINT_STATE_TOPIC = "joint_states"
#: sensor_msgs/Temperature topic published every tick.
TEMPERATURE_TOPIC = "temperature"
#: Joint names in the JointState message.
JOINT_NAMES = ("base_shaft", "follower_shaft")



def read_timer_slack() -> int | None:
    """Return the main thread's timer slack in ns, or None where it cannot be read."""
    try:
        with open("/proc/self/timerslack_ns") as f:
            return int(f.read())
    except (OSError, ValueError):
        return None


def percentile(sorted_values, pct: float) -> float:
    """Nearest-rank percentile of an ascending sequence (same unit as the values).

    :param sorted_values: values sorted ascending.
    :param pct: percentile in 0..100.
    :return: the value, or NaN for an empty sequence.
    """
    n = len(sorted_values)
    if n == 0:
        return math.nan
    rank = max(1, math.ceil(pct / 100.0 * n))
    return float(sorted_values[min(rank, n) - 1])


def summarize_us(values_ns) -> dict:
    """Summarize nanosecond samples as µs statistics (n, min, p50, p90, p99, p99.9, max, mean)."""
    values = sorted(values_ns)
    n = len(values)
    if n == 0:
        return {"n": 0}
    return {
        "n": n,
        "min_us": values[0] / 1e3,
        "p50_us": percentile(values, 50) / 1e3,
        "p90_us": percentile(values, 90) / 1e3,
        "p99_us": percentile(values, 99) / 1e3,
        "p999_us": percentile(values, 99.9) / 1e3,
        "max_us": values[-1] / 1e3,
        "mean_us": sum(values) / n / 1e3,
    }


class StopFlag:
    """Set by SIGINT/SIGTERM; polled by the loops (rclpy's own signal handlers are disabled)."""

    def __init__(self) -> None:
        """Create an unset flag."""
        self.requested = False
        self.signal = None

    def install(self) -> None:
        """Install Python handlers for SIGINT and SIGTERM that only set the flag."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, _frame) -> None:
        self.requested = True
        self.signal = signal.Signals(signum).name


class TickStats:
    """Tick timing on a fixed deadline grid (ns, steady clock), counted by the product
    node's own LoopHealth so that both nodes' overruns and percentiles mean the same."""

    def __init__(self, period_ns: int) -> None:
        """Create empty statistics for a nominal period of ``period_ns`` nanoseconds."""
        self.period_ns = period_ns
        self.reset()

    def reset(self) -> None:
        """Drop all samples (used at the end of the warm-up)."""
        self.health = LoopHealth(self.period_ns)
        self.lateness_ns = array("q")
        self.work_ns = array("q")

    def record(self, now_ns: int, deadline_ns: int) -> int:
        """Record a tick that started at ``now_ns`` for ``deadline_ns``; return the next deadline.

        A tick a whole period or more past its deadline lost those periods (overruns, as the
        product node counts them); the next deadline skips them, keeping the grid's phase.
        """
        late = now_ns - deadline_ns
        lost = max(0, late) // self.period_ns
        self.health.record_tick(now_ns, late, lost)
        self.lateness_ns.append(late)
        return deadline_ns + (lost + 1) * self.period_ns

    def record_work(self, work_ns: int) -> None:
        """Record the time spent in one tick's work (publishing), in ns."""
        self.work_ns.append(work_ns)

    def report(self) -> dict:
        """The loop statistics with LoopHealth's keys, plus lateness and work summaries."""
        return {**self.health.statistics(), "lateness": summarize_us(self.lateness_ns),
                "work": summarize_us(self.work_ns)}


class BareNode:
    """The bare baseline: publishers, command subscriptions, tick function, timing loops."""

    def __init__(self, args: argparse.Namespace, stop: StopFlag) -> None:
        """Create the node, its 10 publishers and 4 subscriptions, and the executor."""
        self.args = args
        self.stop = stop
        self.period_ns = round(1e9 / args.rate)
        self.stats = TickStats(self.period_ns)
        self.node = rclpy.create_node(args.node_name, namespace=args.namespace)
        qos = args.qos_depth
        self.joint_pub = self.node.create_publisher(JointState, JOINT_STATE_TOPIC, qos)
        self.float_pubs = [self.node.create_publisher(Float64, t, qos) for t in FLOAT_TOPICS]
        self.bool_pubs = [self.node.create_publisher(Bool, t, qos) for t in BOOL_TOPICS]
        self.temp_pub = self.node.create_publisher(Temperature, TEMPERATURE_TOPIC, qos)
        self.commands = dict.fromkeys(COMMAND_TOPICS, 0.0)
        self.commands_received = 0
        self.subs = [
            self.node.create_subscription(
                Float64, topic, self._make_command_cb(topic), qos
            )
            for topic in COMMAND_TOPICS
        ]
        # Preallocated messages, mutated in place every tick.
        self.joint_msg = JointState()
        self.joint_msg.name = list(JOINT_NAMES)
        self.float_msgs = [Float64() for _ in FLOAT_TOPICS]
        self.bool_msgs = [Bool() for _ in BOOL_TOPICS]
        self.temp_msg = Temperature()
        self.temp_msg.header.frame_id = "clutch"
        self.ros_clock = self.node.get_clock()
        self.cpu_start = None
        if args.executor == "events":
            self.executor = EventsExecutor()
        else:
            self.executor = SingleThreadedExecutor()
        if args.scheme != "poll":
            # Not in poll: the EventsExecutor would queue one event per command message that
            # nobody ever dispatches.
            self.executor.add_node(self.node)

    def _make_command_cb(self, topic: str):
        def callback(msg: Float64) -> None:
            self.commands[topic] = msg.data
            self.commands_received += 1

        return callback

    def begin_measurement(self) -> None:
        """Reset the tick statistics and take the CPU/wall snapshots at the end of the warm-up."""
        self.stats.reset()
        self.commands_received = 0
        ru = resource.getrusage(resource.RUSAGE_SELF)
        self.cpu_start = (time.monotonic_ns(), ru, time.thread_time())

    def cpu_report(self) -> dict:
        """CPU used since :meth:`begin_measurement` (s, and fraction of one core)."""
        if self.cpu_start is None:
            return {}
        wall0, ru0, thread0 = self.cpu_start
        wall_s = (time.monotonic_ns() - wall0) * 1e-9
        ru1 = resource.getrusage(resource.RUSAGE_SELF)
        thread_s = time.thread_time() - thread0
        cpu_s = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
        return {
            "wall_s": wall_s,
            "cpu_s": cpu_s,
            "cpu_fraction": cpu_s / wall_s,
            "cpu_main_thread_s": thread_s,
            "cpu_main_thread_fraction": thread_s / wall_s,
            "voluntary_ctx_switches": ru1.ru_nvcsw - ru0.ru_nvcsw,
            "involuntary_ctx_switches": ru1.ru_nivcsw - ru0.ru_nivcsw,
        }

    def drain_commands(self) -> None:
        """Take all pending command messages without an executor (``poll`` scheme)."""
        for topic, sub in zip(COMMAND_TOPICS, self.subs, strict=True):
            handle = sub.handle
            while True:
                taken = handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                self.commands[topic] = taken[0].data
                self.commands_received += 1

    def tick(self) -> None:
        """Publish the 10 state messages of one tick (values are placeholders, no physics)."""
        k = self.stats.health.ticks
        cmd = self.commands
        stamp = self.ros_clock.now().to_msg()
        js = self.joint_msg
        js.header.stamp = stamp
        js.position = [k * 1e-3, k * 0.9e-3]
        js.velocity = [1.0, 0.9]
        js.effort = [cmd["drive_torque"], cmd["load_torque"]]
        self.joint_pub.publish(js)
        values = (0.3 * cmd["normal_force"], 0.1, cmd["normal_force"], 42.0, cmd["shift_force"])
        for pub, msg, value in zip(self.float_pubs, self.float_msgs, values, strict=True):
            msg.data = value
            pub.publish(msg)
        for pub, msg in zip(self.bool_pubs, self.bool_msgs, strict=True):
            msg.data = bool(k & 1)
            pub.publish(msg)
        tm = self.temp_msg
        tm.header.stamp = stamp
        tm.temperature = 20.0
        self.temp_pub.publish(tm)

    # ----------------------------------------------------------------- timer scheme
    def run_timer(self, measure_start_ns: int, end_ns: int) -> None:
        """Drive ticks from an rclpy STEADY_TIME timer."""
        state = {"deadline": None, "measuring": False}
        timer = None

        def on_timer() -> None:
            now = time.monotonic_ns()
            if state["deadline"] is None:
                # rcl has already advanced the timer: next call = this deadline + period.
                state["deadline"] = now + timer.time_until_next_call() - self.period_ns
            if not state["measuring"] and now >= measure_start_ns:
                self.begin_measurement()
                state["measuring"] = True
            state["deadline"] = self.stats.record(now, state["deadline"])
            self.tick()
            self.stats.record_work(time.monotonic_ns() - now)
            if self.stop.requested or now >= end_ns:
                raise _StopSpin

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        timer = self.node.create_timer(self.period_ns * 1e-9, on_timer, clock=steady)
        try:
            if self.args.executor == "single":
                self.executor.spin()
            else:
                while not self.stop.requested and time.monotonic_ns() < end_ns:
                    self.executor.spin_once(timeout_sec=0.1)
        except _StopSpin:
            pass
        finally:
            timer.cancel()

    # ----------------------------------------------------------------- loop / poll schemes
    def run_loop(self, measure_start_ns: int, end_ns: int) -> None:
        """Drive ticks from a hand-written absolute-deadline loop (``loop`` / ``poll``)."""
        period = self.period_ns
        guard_ns = int(self.args.guard_us * 1e3)
        busy_ns = int(self.args.busy_us * 1e3)
        use_executor = self.args.scheme == "loop"
        drain = not use_executor or self.args.drain_at_tick
        spin_once = self.executor.spin_once
        clock = time.monotonic_ns
        stats = self.stats
        measuring = False
        deadline = clock() + period
        while not self.stop.requested:
            if use_executor:
                # Serve subscriptions until guard_ns before the deadline.
                remaining = deadline - clock()
                while remaining > guard_ns:
                    spin_once(timeout_sec=(remaining - guard_ns) * 1e-9)
                    remaining = deadline - clock()
            remaining = deadline - clock()
            if remaining > busy_ns:
                time.sleep((remaining - busy_ns) * 1e-9)
            now = clock()
            while now < deadline:
                now = clock()
            if not measuring and now >= measure_start_ns:
                self.begin_measurement()
                measuring = True
            deadline = stats.record(now, deadline)
            if drain:
                self.drain_commands()
            self.tick()
            stats.record_work(clock() - now)
            if now >= end_ns:
                break

    def close(self) -> None:
        """Destroy the node and shut the executor down."""
        self.executor.shutdown()
        self.node.destroy_node()


class _StopSpin(Exception):
    """Raised from the timer callback to leave ``executor.spin()``."""


def parse_args(argv=None) -> argparse.Namespace:
    """Parse the command line."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--scheme", choices=("loop", "timer", "poll"), default="loop")
    p.add_argument("--rate", type=float, default=1000.0, help="tick rate [Hz]")
    p.add_argument("--duration", type=float, default=20.0,
                   help="measured duration [s], after the warm-up; 0 = until SIGINT/SIGTERM")
    p.add_argument("--warmup", type=float, default=1.0,
                   help="ticks during the first WARMUP s are not measured [s]")
    p.add_argument("--guard-us", type=float, default=300.0,
                   help="loop: stop calling spin_once this long before the deadline [µs]")
    p.add_argument("--busy-us", type=float, default=300.0,
                   help="loop/poll: busy-wait this final window before the deadline [µs]")
    p.add_argument("--drain-at-tick", action=argparse.BooleanOptionalAction, default=True,
                   help="loop: also take pending commands with take_message() at each tick, so "
                        "that commands arriving in the guard window are not a period late")
    p.add_argument("--timerslack-ns", type=int, default=1,
                   help="prctl(PR_SET_TIMERSLACK) for the process [ns]; 0 = kernel default")
    p.add_argument("--gc", choices=("default", "freeze", "off"), default="freeze",
                   help="garbage collector policy after setup")
    p.add_argument("--fifo-prio", type=int, default=50,
                   help="SCHED_FIFO priority of the tick thread (silently stays SCHED_OTHER "
                        "without CAP_SYS_NICE; see 'fifo' in the report); 0 = normal scheduling")
    p.add_argument("--namespace", default="", help="node namespace, e.g. /bench")
    p.add_argument("--node-name", default="bare_clutch_sim")
    p.add_argument("--qos-depth", type=int, default=10)
    return p.parse_args(argv)


def main(argv=None) -> int:
    """Run the bare node and print the JSON report on stdout."""
    args = parse_args(argv)
    slack_set = set_timer_slack(args.timerslack_ns)  # before rclpy.init: DDS threads inherit it
    stop = StopFlag()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop.install()
    bare = BareNode(args, stop)
    fifo_set = set_fifo_priority(args.fifo_prio)
    if args.gc != "default":
        gc.collect()
        gc.freeze()
        if args.gc == "off":
            gc.disable()
    start_ns = time.monotonic_ns()
    measure_start_ns = start_ns + int(args.warmup * 1e9)
    end_ns = measure_start_ns + int(args.duration * 1e9) if args.duration > 0 else 2**62
    try:
        if args.scheme == "timer":
            bare.run_timer(measure_start_ns, end_ns)
        else:
            bare.run_loop(measure_start_ns, end_ns)
    finally:
        report = {
            "scheme": args.scheme,
            "executor": args.executor,
            "rate_hz": args.rate,
            "period_us": bare.period_ns / 1e3,
            "guard_us": args.guard_us if args.scheme == "loop" else None,
            "busy_us": args.busy_us if args.scheme != "timer" else None,
            "drain_at_tick": (args.scheme == "poll"
                              or (args.scheme == "loop" and args.drain_at_tick)),
            "timerslack_ns": read_timer_slack(),
            "timerslack_set": slack_set,
            "gc": args.gc,
            "fifo": fifo_set,
            "stopped_by": stop.signal or "duration",
            **bare.cpu_report(),
            **bare.stats.report(),
            "commands_received": bare.commands_received,
            "loadavg_1min": os.getloadavg()[0],
        }
        sys.stdout.write(json.dumps(report) + "\n")
        sys.stdout.flush()
        bare.close()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
