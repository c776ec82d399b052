"""A controller-like client talking to a real clutch_sim node process over topics.

Each harness gets its own ROS domain id, so tests run in parallel without cross-talk. Every
wait has a timeout and every process a hard kill, so nothing hangs CI.
"""

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64
from std_srvs.srv import Trigger

import msg_adapters.ros_env  # noqa: F401
from support import NodeProcess

STATE_TOPICS = {"joint_states": JointState, "clutch_torque": Float64, "slip": Float64,
                "applied_normal_force": Float64, "power": Float64, "shift_position": Float64,
                "locked": Bool, "engaged": Bool, "faulted": Bool, "temperature": Temperature}


SERVICE_SETTLE_S = 0.3


class Controller:
    """Plays the controller under test: publishes commands, calls services, collects state."""

    def __init__(self, domain_id: int, namespace: str = "/clutch",
                 node_name: str = "clutch_sim", state_topics: dict | None = None,
                 services: tuple[str, ...] = ()):
        """`state_topics`: role -> message type of the node's state topics (the single
        clutch's by default); `services`: the node's services beyond step, reset,
        reset_fault and trigger_fault (e.g. a driveline clutch's 'c1/trigger_fault')."""
        state_topics = state_topics or STATE_TOPICS
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node("controller_under_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.ns = namespace.rstrip("/")
        self.service_prefix = f"{self.ns}/{node_name}"
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        # transient_local: also the last state of a triggered node, published before we
        # joined (the node's state publishers offer it in every mode).
        latched = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.state_topics = dict(state_topics)
        self.received: dict[str, list] = {topic: [] for topic in state_topics}
        for topic, kind in state_topics.items():
            self.node.create_subscription(kind, f"{self.ns}/{topic}",
                                          self.received[topic].append, latched)
        self.diagnostics: list[DiagnosticArray] = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append,
                                      reliable)
        self.publishers: dict[str, object] = {}
        self.clients = {name: self.node.create_client(Trigger, f"{self.service_prefix}/{name}")
                        for name in ("step", "reset", "reset_fault", "trigger_fault",
                                     *services)}

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin_until(self, predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout_s} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def wait_ready(self, node_process: NodeProcess | None = None, timeout_s: float = 30.0):
        """Until the node's services answer and its publishers and our subscriptions match."""
        def ready():
            if node_process is not None and node_process.process.poll() is not None:
                raise RuntimeError("node exited: " + node_process.output()[1])
            return (all(c.service_is_ready() for c in self.clients.values())
                    and all(self.node.count_publishers(f"{self.ns}/{t}")
                            for t in self.state_topics))
        self.spin_until(ready, timeout_s, "the node's services and topics")
        # service_is_ready() says our side has matched the node's service. The node matches
        # our reply reader on its own discovery schedule, and rmw_fastrtps drops a reply
        # whose reader is not matched within 100 ms: on a loaded machine the first call's
        # answer was lost once (a 20 s timeout). Give the node's discovery time to catch up.
        settle_until = time.monotonic() + SERVICE_SETTLE_S
        self.spin_until(lambda: time.monotonic() > settle_until, 2 * SERVICE_SETTLE_S,
                        "the node's side of the services")

    def publish(self, name: str, value: float, topic: str | None = None) -> None:
        """Publish a Float64 command and wait until the node has acknowledged it."""
        self.publish_message(topic or f"{self.ns}/{name}", Float64(data=value))

    def publish_changes(self, inputs: dict[str, float], sent: dict[str, float]) -> None:
        """Publish each input whose value differs from the one last `sent` (updated)."""
        for name, value in inputs.items():
            if sent[name] != value:
                self.publish(name, value)
                sent[name] = value

    def publish_joint_commands(self, names, efforts, positions=(), velocities=()) -> None:
        """A JointState on joint_commands, stamped, as ros2_control's topic system writes
        it; acknowledged by the node before this returns."""
        message = JointState(name=list(names), effort=[float(v) for v in efforts],
                             position=[float(v) for v in positions],
                             velocity=[float(v) for v in velocities])
        message.header.stamp = self.node.get_clock().now().to_msg()
        self.publish_message(f"{self.ns}/joint_commands", message)

    def publish_message(self, topic: str, message) -> None:
        """Publish and wait until the node has acknowledged it (reliable QoS), so a
        following ~/step surely sees it."""
        if topic not in self.publishers:
            publisher = self.node.create_publisher(
                type(message), topic,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            self.publishers[topic] = publisher
            self.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0,
                            f"a subscriber on {topic}")
        publisher = self.publishers[topic]
        publisher.publish(message)
        if not publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=10)):
            raise TimeoutError(f"{topic} was not acknowledged")

    def call(self, service: str, timeout_s: float = 20.0) -> Trigger.Response:
        future = self.clients[service].call_async(Trigger.Request())
        self.spin_until(future.done, timeout_s, f"~/{service}")
        return future.result()

    def _call_and_collect(self, service: str) -> tuple[Trigger.Response, dict]:
        counts = {t: len(v) for t, v in self.received.items()}
        response = self.call(service)
        self.spin_until(lambda: all(len(v) > counts[t] for t, v in self.received.items()),
                        20.0, f"the state published by ~/{service}")
        return response, {t: v[-1] for t, v in self.received.items()}

    def step(self, periods: int = 1) -> dict:
        """Advance `periods` lockstep periods; the state messages of the last one."""
        for _ in range(periods):
            response, state = self._call_and_collect("step")
            assert response.success, response.message
        return state

    def reset(self) -> dict:
        """~/reset, then one lockstep period: the state the reset produced."""
        response = self.call("reset")
        assert response.success, response.message
        return self.step()

    def set_parameter(self, name: str, value: ParameterValue):
        client = self.node.create_client(SetParameters, f"{self.service_prefix}/set_parameters")
        self.spin_until(client.service_is_ready, 20.0, "set_parameters")
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter(name=name, value=value)]))
        self.spin_until(future.done, 20.0, "set_parameters answer")
        return future.result().results[0]

    def get_parameter(self, name: str) -> ParameterValue:
        client = self.node.create_client(GetParameters, f"{self.service_prefix}/get_parameters")
        self.spin_until(client.service_is_ready, 20.0, "get_parameters")
        future = client.call_async(GetParameters.Request(names=[name]))
        self.spin_until(future.done, 20.0, "get_parameters answer")
        return future.result().values[0]


def speeds(state: dict) -> tuple[float, float]:
    joint = state["joint_states"]
    return joint.velocity[0], joint.velocity[1]


def sim_time(state: dict) -> float:
    stamp = state["joint_states"].header.stamp
    return stamp.sec + stamp.nanosec * 1e-9
