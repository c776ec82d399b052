#!/usr/bin/env python3
"""Latency probe: bare ping/pong round trip, and command -> state latency of a clutch node.

Modes:

* ``--mode rtt``: publishes ``<ns>/ping`` (Float64, unique value per sample) and measures the
  time until ``<ns>/pong`` carries that value back (needs ``echo_node.py``).
* ``--mode cmd``: publishes ``<ns>/normal_force`` (Float64, unique value per sample) and
  measures the time until the first ``<ns>/applied_normal_force`` message carrying that value
  (needs ``bare_node.py`` or the product node in namespace ``<ns>``).

Both timestamps are taken in this process only (``time.monotonic_ns``, steady clock): just
before ``publish()`` and at the entry of the subscription callback.  Samples are spaced by a
random gap (``--gap-ms``) so that, in ``cmd`` mode, commands hit random phases of the node's
tick.  A JSON report (µs) is written to stdout.

Example, from the repository root, against ``bare_node.py --namespace /bench``::

    ROS_DOMAIN_ID=62 python bench/latency_probe.py --mode cmd --namespace /bench --samples 2000
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

# Shared helpers live next to this script (sys.path[0] when it is run as a script).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_node import StopFlag, summarize_us

from msg_adapters.scheduling import set_timer_slack


class Probe:
    """Publishes unique values on one topic and timestamps their arrival on another."""

    def __init__(self, node, out_topic: str, in_topic: str, qos_depth: int) -> None:
        """Create the publisher ``out_topic`` and the subscription ``in_topic`` (Float64)."""
        self.node = node
        self.pub = node.create_publisher(Float64, out_topic, qos_depth)
        self.sub = node.create_subscription(Float64, in_topic, self._on_msg, qos_depth)
        self.pending: float | None = None
        self.received_ns: int | None = None
        self.messages_in = 0

    def _on_msg(self, msg: Float64) -> None:
        now = time.monotonic_ns()
        self.messages_in += 1
        if self.pending is not None and self.received_ns is None and msg.data == self.pending:
            self.received_ns = now

    def send(self, value: float) -> int:
        """Publish ``value`` and return the send timestamp (ns, steady clock)."""
        self.pending = value
        self.received_ns = None
        msg = Float64()
        msg.data = value
        t0 = time.monotonic_ns()
        self.pub.publish(msg)
        return t0


def spin_for(executor, seconds: float, until=None) -> bool:
    """Spin ``executor`` for up to ``seconds`` [s]; stop early once ``until()`` is true."""
    end = time.monotonic() + seconds
    while True:
        if until is not None and until():
            return True
        remaining = end - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(remaining, 0.05))


def main(argv=None) -> int:
    """Run the probe and print the JSON report."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mode", choices=("rtt", "cmd"), required=True)
    p.add_argument("--namespace", default="", help="target namespace, e.g. /bench")
    p.add_argument("--samples", type=int, default=2000, help="measured samples")
    p.add_argument("--warmup", type=int, default=50, help="discarded samples before measuring")
    p.add_argument("--gap-ms", type=float, nargs=2, default=(2.0, 5.0), metavar=("MIN", "MAX"),
                   help="random pause between samples [ms]")
    p.add_argument("--timeout", type=float, default=0.5, help="per-sample timeout [s]")
    p.add_argument("--discovery-timeout", type=float, default=20.0, help="[s]")
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--timerslack-ns", type=int, default=1,
                   help="prctl(PR_SET_TIMERSLACK) [ns]; 0 = kernel default (50 µs)")
    p.add_argument("--qos-depth", type=int, default=10)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)

    set_timer_slack(args.timerslack_ns)
    stop = StopFlag()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop.install()
    ns = args.namespace.strip("/")
    prefix = f"/{ns}/" if ns else ""
    node = rclpy.create_node("bench_latency_probe")
    names = ("ping", "pong") if args.mode == "rtt" else ("normal_force", "applied_normal_force")
    out_topic, in_topic = (prefix + name for name in names)
    probe = Probe(node, out_topic, in_topic, args.qos_depth)
    executor = EventsExecutor() if args.executor == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    rng = random.Random(args.seed)
    report = {"mode": args.mode, "out_topic": out_topic, "in_topic": in_topic}
    try:
        matched = spin_for(
            executor, args.discovery_timeout,
            lambda: stop.requested or (
                probe.pub.get_subscription_count() > 0 and probe.sub.get_publisher_count() > 0),
        )
        if not matched or stop.requested:
            report["error"] = "no peer discovered" if not matched else "interrupted"
            return _finish(report, 1)
        spin_for(executor, 0.5)  # let the reliable reader/writer handshake settle
        latencies = []
        lost = 0
        base = 1000.0 + rng.randrange(1000) * 1e2  # stays within limits.max_force (1e6 N)
        for i in range(args.warmup + args.samples):
            if stop.requested:
                break
            t0 = probe.send(base + i)
            got = spin_for(executor, args.timeout, lambda: probe.received_ns is not None)
            if i >= args.warmup:
                if got:
                    latencies.append(probe.received_ns - t0)
                else:
                    lost += 1
            spin_for(executor, rng.uniform(*args.gap_ms) * 1e-3)
        stats = summarize_us(latencies)
        report.update(
            {
                "samples": len(latencies),
                "lost": lost,
                "median_us": stats.get("p50_us"),
                "p99_us": stats.get("p99_us"),
                "latency": stats,
                "messages_in": probe.messages_in,
                "interrupted": stop.requested,
            }
        )
        return _finish(report, 0)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def _finish(report: dict, code: int) -> int:
    sys.stdout.write(json.dumps(report) + "\n")
    sys.stdout.flush()
    return code


if __name__ == "__main__":
    sys.exit(main())
