#!/usr/bin/env python3
"""The smallest closed-loop controller for the triggered mode: answers every
``<ns>/joint_states`` with one ``<ns>/normal_force`` (std_msgs/Float64, ``--force`` N) and does
nothing else. A triggered node advances one period per ``normal_force``, so the loop runs as
fast as the two processes can pass messages.

With ``--round-trip`` it answers every ``<ns>/pong`` with one ``<ns>/ping`` instead (both
Float64), against ``echo_node.py``: two processes passing one message back and forth, the
floor of the loop above, counted by the same code.

It prints ``looping`` at the first message it answers, and at SIGINT/SIGTERM one JSON line:
``answers`` counted from ``--warmup`` seconds after that on, and the seconds between the
first and the last of them (``span_s``). ``fixture_steps.py`` runs
it; by hand, next to a triggered node in ``/clutch``::

    ROS_DOMAIN_ID=62 python bench/triggered_controller.py --namespace /clutch
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bare_node import StopFlag

from msg_adapters.messages.cdr import encode_float64
from msg_adapters.ros_program import shut_down


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--namespace", default="/clutch")
    parser.add_argument("--force", type=float, default=100.0, help="the command [N]")
    parser.add_argument("--warmup", type=float, default=1.0, help="answers not counted [s]")
    parser.add_argument("--round-trip", action="store_true",
                        help="answer pong with ping (echo_node.py's topics)")
    args = parser.parse_args(argv)
    stop = StopFlag()
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    stop.install()
    node = rclpy.create_node("triggered_controller", namespace=args.namespace)
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    answer = node.create_publisher(Float64, "ping" if args.round_trip else "normal_force",
                                   reliable)
    command = encode_float64(args.force)  # the same bytes every time
    counted_from = float("inf")
    received, answers, first_s, last_s = 0, 0, None, None

    def on_message(_raw: bytes) -> None:
        nonlocal counted_from, received, answers, first_s, last_s
        answer.publish(command)
        received += 1
        now = time.monotonic()
        if received == 1:
            counted_from = now + args.warmup
            print("looping", flush=True)
        elif now >= counted_from:
            answers += 1
            first_s = now if first_s is None else first_s
            last_s = now

    # An answer published before our publisher has matched the other side's subscription
    # would be lost, and with it the loop: subscribe only then (discovery needs no spinning).
    while not answer.get_subscription_count() and not stop.requested:
        time.sleep(0.01)
    if args.round_trip:
        pong = node.create_subscription(Float64, "pong", on_message, reliable, raw=True)
        while not pong.get_publisher_count() and not stop.requested:
            time.sleep(0.01)
    else:  # transient local: the state at t = 0, published before we joined, starts the loop
        node.create_subscription(JointState, "joint_states", on_message, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL), raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    while args.round_trip and not received and not stop.requested:
        answer.publish(command)  # a ping starts the loop; again while none came back
        executor.spin_once(timeout_sec=0.25)
    try:
        while not stop.requested:
            executor.spin_once(timeout_sec=0.1)
    finally:
        span_s = (last_s - first_s) if answers > 1 else 0.0
        print(json.dumps({"answers": answers, "span_s": span_s}), flush=True)
        shut_down(executor, node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
