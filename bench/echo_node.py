#!/usr/bin/env python3
"""Echo node for the bare round-trip baseline: ``ping`` (Float64) -> ``pong`` (same value).

The value is republished from inside the subscription callback, i.e. immediately; the node
does nothing else.  ``latency_probe.py --mode rtt`` measures ping -> pong with it.

Example, from the repository root::

    ROS_DOMAIN_ID=62 python bench/echo_node.py --executor events --duration 60
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

# Shared helpers live next to this script (sys.path[0] when it is run as a script).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_node import StopFlag

from msg_adapters.scheduling import set_timer_slack


def main(argv=None) -> int:
    """Run the echo node until ``--duration`` seconds have passed or SIGINT/SIGTERM."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--duration", type=float, default=0.0, help="run time [s]; 0 = until a signal")
    p.add_argument("--namespace", default="")
    p.add_argument("--timerslack-ns", type=int, default=1,
                   help="prctl(PR_SET_TIMERSLACK) [ns]; 0 = kernel default (50 µs)")
    p.add_argument("--qos-depth", type=int, default=10)
    args = p.parse_args(argv)

    set_timer_slack(args.timerslack_ns)
    stop = StopFlag()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop.install()
    node = rclpy.create_node("bench_echo", namespace=args.namespace)
    pong_pub = node.create_publisher(Float64, "pong", args.qos_depth)
    echoed = 0

    def on_ping(msg: Float64) -> None:
        nonlocal echoed
        pong_pub.publish(msg)
        echoed += 1

    node.create_subscription(Float64, "ping", on_ping, args.qos_depth)
    executor = EventsExecutor() if args.executor == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + args.duration if args.duration > 0 else float("inf")
    try:
        while not stop.requested and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)  # bounded, so signals are seen promptly
    finally:
        sys.stderr.write(f"echo_node: echoed {echoed} messages\n")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
