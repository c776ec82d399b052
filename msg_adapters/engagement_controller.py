"""The example engagement controller as a ROS 2 node (`clutch-sim-controller`).

Node `engagement_controller`, names relative (run it in the plant's namespace): it answers
every `joint_states` message with one command computed from that state, the message's stamp
taken as the time (the plant stamps simulated time). `actuator` (read-only) chooses what it
commands (std_msgs/Float64):

- '' (default): `normal_force`, N, from clutch_sim.control.engagement;
- hydraulic: `pressure_command`, Pa, from clutch_sim.control.actuator_engagement: a fill
  pulse and a hold at its kiss pressure estimate, then the same slip profile through its
  pressure-to-force map; it learns its kiss pressure and fill time constant estimates from
  every engagement;
- electromechanical: `position_command`, m, from
  clutch_sim.control.electromechanical_engagement: travel to its kiss point estimate, then
  the slip profile through the force curve; it learns the wear from every engagement.

It reacts to states only, no timer, so it closes the loop with a realtime plant and with
one that advances a period per command alike. A state that arrives before anyone subscribes
to the command waits for that subscriber (its command would be lost, and a plant that
advances per command would wait for it forever). The joints are found by name
(`base_joint`, `follower_joint`); every setting of the law is a read-only parameter of the
same name as in its settings class (behind an actuator the slip gains default lower).

Services (std_srvs/Trigger): `~/engage` re-arms: the next state starts a new engagement
(keeping what the actuator modes have learnt); `~/release` opens the clutch (a 0 command)
from the next state until `~/engage`. The controller engages from its first state without
being asked.
"""

import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks, QoSPublisherMatchedInfo
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from clutch_sim.control.actuator_engagement import HOLDING, RELEASED
from clutch_sim.control.closed_loop import (
    JOINT_PARAMETERS,
    StampClock,
    check_joint_names,
    engagement_law,
)
from clutch_sim.sim_time import NS_PER_S
from msg_adapters.ros_program import (
    EXIT_BAD_START,
    answer_own_arguments,
    create_node,
    shut_down,
    start_ros,
)

NODE_NAME = "engagement_controller"
PROGRAM = "clutch-sim-controller"
SPIN_TIMEOUT_S = 0.1  # how soon a stop request is noticed while nothing arrives
SUBSCRIBE_POLL_S = 0.02  # how often to look for the plant's joint_states before it appears


class EngagementControllerNode(Node):
    """Raises ValueError from the constructor when a parameter is not a valid setting."""

    def __init__(self):
        super().__init__(NODE_NAME)
        # Dynamically typed so that `-p engagement_time_s:=1` reads as 1.0 s.
        read_only = ParameterDescriptor(read_only=True, dynamic_typing=True)
        self.joints = {name: self.declare_parameter(name, default, read_only).value
                       for name, default in JOINT_PARAMETERS.items()}
        check_joint_names(self.joints)
        self.actuator = self.declare_parameter("actuator", "", read_only).value
        command_topic, self.controller = engagement_law(
            self.actuator,
            lambda name, default: self.declare_parameter(name, default, read_only).value)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._unanswered: JointState | None = None  # the latest state before a subscriber
        self._stamp_clock = StampClock()  # the controller's time, from the first state's stamp
        self._command = self.create_publisher(
            Float64, command_topic, reliable,
            event_callbacks=PublisherEventCallbacks(matched=self._on_matched))
        self._states = self.resolve_topic_name("joint_states")
        self._subscribe_timer = self.create_timer(SUBSCRIBE_POLL_S, self._subscribe)
        self._phase = ""  # the controller's, as last logged
        self._engagements = 0  # the engagements logged
        self.create_service(Trigger, "~/engage", self._on_engage)
        self.create_service(Trigger, "~/release", self._on_release)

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

    def _on_engage(self, _request, response):
        self.controller.arm()
        response.success = True
        response.message = "engaging from the next state"
        return response

    def _on_release(self, _request, response):
        self.controller.release()
        response.success = True
        response.message = "released from the next state"
        return response

    def _on_state(self, message: JointState) -> None:
        if self._command.get_subscription_count() == 0:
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
        time_s = self._stamp_clock.time_s(stamp.sec * NS_PER_S + stamp.nanosec)
        controller = self.controller
        self._command.publish(Float64(data=controller.command(time_s, base, follower)))
        if self.actuator:
            controller.learn_pending()  # once the command is out: it takes a while
        if controller.engagements != self._engagements:
            self._engagements = controller.engagements
            self._log_start(stamp, follower - base)
        if controller.phase != self._phase:
            self._phase = controller.phase
            self._log_phase(time_s, follower - base)

    def _log_start(self, stamp, slip_rad_s: float) -> None:
        controller = self.controller
        line = (f"engagement {controller.engagements}: engaging from the state stamped "
                f"{stamp.sec}.{stamp.nanosec:09d} s, slip {slip_rad_s:.4g} rad/s")
        if self.actuator:
            line += f"; {controller.plan_text()}"
        else:
            line += f", over {controller.profile.engagement_time_s:.4g} s"
        self.get_logger().info(line)

    def _log_phase(self, time_s: float, slip_rad_s: float) -> None:
        """A line where the controller holds the clutch (and what it learnt) or opens it."""
        controller, log = self.controller, self.get_logger()
        phase = controller.phase
        if phase == HOLDING:
            log.info(f"holding from {time_s:.4f} s at slip {slip_rad_s:.4g} rad/s: ramping to "
                     f"{controller.force_settings.holding_force_n:g} N")
            if self.actuator and controller.lessons:
                log.info(f"learnt: {controller.lesson_text(controller.lessons[-1])}")
        elif phase == RELEASED:
            log.info(f"released at {time_s:.4f} s")


USAGE = """\
usage: clutch-sim-controller [-h] [--ros-args ROS_ARGUMENTS ...]

The example engagement controller as the ROS 2 node engagement_controller, all names
relative: run it in the plant's namespace. It answers every joint_states with one command
that engages the clutch along a smooth slip profile, from the first state on. On a ROS 2
Jazzy install: ros2 run clutch_sim clutch-sim-controller [--ros-args ...]. Everything after
--ros-args is ROS's:

  clutch-sim-controller --ros-args -r __ns:=/clutch
  clutch-sim-controller --ros-args -r __ns:=/clutch -p actuator:=hydraulic

  -r __ns:=/clutch    the plant's namespace
  -p NAME:=VALUE      a setting, read-only, named as its field in
                      clutch_sim/control/engagement.py (and the actuator laws' settings
                      classes), e.g. engagement_time_s:=0.5; ros2 param dump lists them
  -p actuator:=hydraulic  command pressure_command (Pa) instead of normal_force (N);
                      electromechanical: position_command (m)
  --params-file FILE  settings from a parameters file (engagement_controller: or /**:)

Subscribes joint_states (sensor_msgs/JointState; joints base_joint, follower_joint).
Publishes normal_force, pressure_command or position_command (std_msgs/Float64).
Services (std_srvs/Trigger): ~/engage re-arms for a new engagement, ~/release commands 0
  until ~/engage. Reference: docs/engagement_controller.md."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    answered = answer_own_arguments(PROGRAM, USAGE, argv)
    if answered is not None:
        return answered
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
