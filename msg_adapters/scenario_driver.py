"""A stand-in controller that plays a scenario's inputs to a running node in real time:
commands on its topics, events through its services (`clutch-sim drive`).

It does not read the node's parameters, so it cannot tell an input they make inert; the
node answers an event it refuses (a fault trigger with faults disabled), and the driver
says so on stderr."""

import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from clutch_sim.run.scenario import pop_due_events

EVENT_SERVICES = {"trigger_fault": "trigger_fault", "reset_fault": "reset_fault",
                  "reset": "reset"}


class ScenarioDriver:
    def __init__(self, node: Node, namespace: str, node_name: str, scenario):
        self.node, self.scenario = node, scenario
        prefix = namespace.rstrip("/")
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        # Only the profiled inputs: the node's defaults stand for the others.
        self.publishers = {name: node.create_publisher(Float64, f"{prefix}/{name}", reliable)
                           for name in scenario.profiles}
        self.clients = {action: node.create_client(Trigger, f"{prefix}/{node_name}/{service}")
                        for action, service in EVENT_SERVICES.items()}

    def wait_for_node(self, timeout_s: float) -> str:
        """'' once every command topic has a subscriber and the services answer."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if (all(p.get_subscription_count() for p in self.publishers.values())
                    and all(c.service_is_ready() for c in self.clients.values())):
                return ""
            rclpy.spin_once(self.node, timeout_sec=0.05)
        unheard = [p.topic_name for p in self.publishers.values()
                   if not p.get_subscription_count()]
        if unheard and all(c.service_is_ready() for c in self.clients.values()):
            return "the node does not subscribe to " + ", ".join(unheard)
        return f"no clutch_sim node answered within {timeout_s:g} s"

    def run(self, rate_hz: float, keep_running) -> float:
        """Publish at `rate_hz` on an absolute steady-clock schedule; returns seconds run."""
        period_ns = round(1e9 / rate_hz)
        start_ns = time.monotonic_ns()
        pending = list(self.scenario.events)
        calls = []
        ticks = round(self.scenario.duration_s * rate_hz)
        for tick in range(ticks + 1):
            if not keep_running():
                break
            time_s = tick * period_ns * 1e-9
            for event in pop_due_events(pending, time_s, period_ns * 1e-9):
                calls.append((event, self.clients[event.action].call_async(Trigger.Request())))
            for name, publisher in self.publishers.items():
                publisher.publish(Float64(data=self.scenario.profiles[name](time_s)))
            rclpy.spin_once(self.node, timeout_sec=0.0)  # service answers
            delay_ns = start_ns + (tick + 1) * period_ns - time.monotonic_ns()
            if delay_ns > 0:
                time.sleep(delay_ns * 1e-9)
        for event, call in calls:  # the node answers every event before the driver leaves
            rclpy.spin_until_future_complete(self.node, call, timeout_sec=2.0)
            answer = call.result()
            if answer is not None and not answer.success:
                print(f"clutch-sim drive: the node refused {event.action} at "
                      f"{event.time_s:g} s: {answer.message}", file=sys.stderr)
        return (time.monotonic_ns() - start_ns) * 1e-9
