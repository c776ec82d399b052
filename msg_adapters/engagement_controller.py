"""The example engagement controller as a ROS 2 node (`clutch-sim-controller`).

Node `engagement_controller`, names relative (run it in the plant's namespace): it answers
every `joint_states` message with one `normal_force` command (std_msgs/Float64, N) computed by
clutch_sim.control.engagement from that state, the message's stamp taken as the time (the
plant stamps simulated time). It reacts to states only, no timer, so it closes the loop with
a realtime plant and with one that advances a period per command alike. A state that arrives
before anyone subscribes to `normal_force` waits for that subscriber (its command would be
lost, and a plant that advances per command would wait for it forever). The joints are found
by name (`base_joint`, `follower_joint`); every setting of the law is a read-only parameter of
the same name as in EngagementSettings.
"""

import sys
from dataclasses import fields

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks, QoSPublisherMatchedInfo
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from clutch_sim.control.engagement import EngagementController, EngagementSettings
from clutch_sim.sim_time import NS_PER_S, to_s
from msg_adapters.ros_program import EXIT_BAD_START, create_node, shut_down, start_ros

NODE_NAME = "engagement_controller"
PROGRAM = "clutch-sim-controller"
SPIN_TIMEOUT_S = 0.1  # how soon a stop request is noticed while nothing arrives
SUBSCRIBE_POLL_S = 0.02  # how often to look for the plant's joint_states before it appears
JOINT_PARAMETERS = {"base_joint": "base_shaft", "follower_joint": "follower_shaft"}


class EngagementControllerNode(Node):
    """Raises ValueError from the constructor when a parameter is not a valid setting."""

    def __init__(self):
        super().__init__(NODE_NAME)
        # Dynamically typed so that `-p engagement_time_s:=1` reads as 1.0 s.
        read_only = ParameterDescriptor(read_only=True, dynamic_typing=True)
        self.joints = {name: self.declare_parameter(name, default, read_only).value
                       for name, default in JOINT_PARAMETERS.items()}
        for name, value in self.joints.items():
            if not isinstance(value, str) or not value:
                raise ValueError(f"{name} = {value!r}: must be a joint name")
        settings = {item.name: _number(item.name, self.declare_parameter(
            item.name, item.default, read_only).value) for item in fields(EngagementSettings)}
        self.controller = EngagementController(EngagementSettings(**settings))
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._unanswered: JointState | None = None  # the latest state before a subscriber
        # The controller's times count from the first state's stamp, in whole nanoseconds: a
        # stamp of wall-clock size as a float second would lose a fraction of a microsecond.
        self._origin_ns: int | None = None
        self._force = self.create_publisher(
            Float64, "normal_force", reliable,
            event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self._states = self.resolve_topic_name("joint_states")
        self._subscribe_timer = self.create_timer(SUBSCRIBE_POLL_S, self._subscribe)

    def _subscribe(self) -> None:
        """Subscribe to joint_states once its publishers are known, with the durability they
        offer (best_available decides on the publishers it sees): transient_local from our
        plant, so a triggered one's state at t = 0, published before we joined, is the first
        to answer; volatile from a replay or any other publisher."""
        if not self.count_publishers(self._states):
            return
        self._subscribe_timer.cancel()
        self.create_subscription(JointState, self._states, self._on_state, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.BEST_AVAILABLE))

    def _on_state(self, message: JointState) -> None:
        if self._force.get_subscription_count() == 0:
            self._unanswered = message
            return
        self._answer(message)

    def _on_matched(self, info: QoSPublisherMatchedInfo) -> None:
        if info.current_count > 0 and self._unanswered is not None:
            message, self._unanswered = self._unanswered, None
            self._answer(message)

    def _answer(self, message: JointState) -> None:
        try:
            base, follower = (message.velocity[message.name.index(self.joints[role])]
                              for role in ("base_joint", "follower_joint"))
        except (ValueError, IndexError):
            self.get_logger().warning(
                f"joint_states without a velocity for {self.joints['base_joint']!r} and "
                f"{self.joints['follower_joint']!r}: no command", throttle_duration_sec=1.0)
            return
        stamp = message.header.stamp
        stamp_ns = stamp.sec * NS_PER_S + stamp.nanosec
        first = self._origin_ns is None
        if first:
            self._origin_ns = stamp_ns
        time_s = to_s(stamp_ns - self._origin_ns)
        was_holding = self.controller.holding
        self._force.publish(Float64(data=self.controller.command_n(time_s, base, follower)))
        if first:
            self.get_logger().info(
                f"engaging from the state stamped {stamp.sec}.{stamp.nanosec:09d} s, slip "
                f"{follower - base:.4g} rad/s, over "
                f"{self.controller.profile.engagement_time_s:.4g} s")
        if self.controller.holding and not was_holding:
            self.get_logger().info(
                f"holding from {time_s:.4f} s after that at slip {follower - base:.4g} rad/s: "
                f"ramping to {self.controller.settings.holding_force_n:g} N")


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} = {value!r}: must be a number")
    return float(value)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    stop = start_ros(PROGRAM, argv)
    node = stop is not None and create_node(PROGRAM, EngagementControllerNode, (ValueError,))
    if not node:
        return EXIT_BAD_START
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while not stop:
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    finally:
        shut_down(executor, node)
    return 0


if __name__ == "__main__":
    sys.exit(main())
