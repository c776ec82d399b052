#!/usr/bin/env python3
"""Echo node for the bare round-trip baseline: ``ping`` (Float64) -> ``pong`` (same value).

The value is republished from inside the subscription callback, i.e. immediately; the node
does nothing else.  ``latency_probe.py --mode rtt`` measures ping -> pong with it.

With ``--states`` it answers every ``normal_force`` (Float64) instead with the messages a
triggered clutch_sim node publishes for a period: the same topics, types, sizes, QoS and
order (joint_states last), the bytes of the plant's state at t = 0 encoded once. That is the
triggered protocol's own traffic with no plant behind it: the floor of the triggered loop
(``fixture_steps.py``).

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
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

# Shared helpers live next to this script (sys.path[0] when it is run as a script).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_node import StopFlag

from clutch_sim.config.parameters import validate
from clutch_sim.run.session import Session
from msg_adapters.messages.state_messages import StateEncoder, publish_order, state_qos, state_types
from msg_adapters.ros_program import shut_down
from msg_adapters.scheduling import set_timer_slack


def state_echo(node) -> tuple[list[int], object]:
    """Answer every normal_force with a triggered node's state messages of one period;
    returns a counter of the answers (a list holding one int) and the subscription."""
    params = validate({"sim.mode": "triggered"})
    states = StateEncoder(params, "clutch_sim").encode(Session(params).last_sample)
    publishers = {role: node.create_publisher(kind, role, state_qos("triggered"))
                  for role, kind in state_types(params).items()}
    order = [(publishers[role], states[role]) for role in publish_order(publishers)]
    answered = [0]

    def on_trigger(_raw: bytes) -> None:
        for publisher, data in order:
            publisher.publish(data)
        answered[0] += 1

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    for publisher, data in order:  # the state the loop starts from, as the node's t = 0
        publisher.publish(data)
    return answered, node.create_subscription(Float64, "normal_force", on_trigger, reliable,
                                              raw=True)


def main(argv=None) -> int:
    """Run the echo node until ``--duration`` seconds have passed or SIGINT/SIGTERM."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--duration", type=float, default=0.0, help="run time [s]; 0 = until a signal")
    p.add_argument("--namespace", default="")
    p.add_argument("--timerslack-ns", type=int, default=1,
                   help="prctl(PR_SET_TIMERSLACK) [ns]; 0 = kernel default (50 µs)")
    p.add_argument("--qos-depth", type=int, default=10)
    p.add_argument("--states", action="store_true",
                   help="answer normal_force with a triggered node's state messages")
    args = p.parse_args(argv)

    set_timer_slack(args.timerslack_ns)
    stop = StopFlag()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop.install()
    node = rclpy.create_node("bench_echo", namespace=args.namespace)
    echoed = [0]
    if args.states:
        echoed, _ = state_echo(node)
    else:
        pong_pub = node.create_publisher(Float64, "pong", args.qos_depth)

        def on_ping(msg: Float64) -> None:
            pong_pub.publish(msg)
            echoed[0] += 1

        node.create_subscription(Float64, "ping", on_ping, args.qos_depth)
    executor = EventsExecutor() if args.executor == "events" else SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + args.duration if args.duration > 0 else float("inf")
    try:
        while not stop.requested and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)  # bounded, so signals are seen promptly
    finally:
        sys.stderr.write(f"echo_node: echoed {echoed[0]} messages\n")
        shut_down(executor, node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
