"""The clutch_sim node: the plant on ROS 2 topics, in real time or in lockstep.

A thin shell: the model (clutch_sim) does the physics, msg_adapters.messages.state_messages
builds the messages, realtime_loop and lockstep_loop tick it; this module wires
subscriptions, publishers, services and parameters, and main() picks the loop.
"""

import json
import sys
from datetime import datetime

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from clutch_sim.bag import BagError, qos_profile
from clutch_sim.config.driveline import is_driveline_name
from clutch_sim.config.impairments import is_impairment_name
from clutch_sim.config.joints import foreign_command_joints
from clutch_sim.config.parameters import ParameterError, unknown_parameter, validate
from clutch_sim.config.schema import PARAMETERS_BY_NAME
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.commands import state_impairment_items
from clutch_sim.run.headless import settle_heap
from clutch_sim.run.impairment_run import CommandImpairments
from clutch_sim.run.impairment_topics import check_impairments
from clutch_sim.run.joint_commands import (
    JOINT_COMMANDS_TOPIC,
    JointCommands,
    joint_inputs,
    read_joint_commands,
)
from clutch_sim.run.loop_health import LoopHealth
from clutch_sim.run.recording_names import (
    EVENTS_TOPIC,
    IMPAIRMENTS_DROPPED,
    impairment_roles,
    is_node_role,
)
from clutch_sim.run.session import Event, Session
from clutch_sim.sim_time import to_ns
from msg_adapters.diagnostics import diagnostics_message
from msg_adapters.lockstep_loop import LockstepLoop
from msg_adapters.messages.impaired_states import ImpairedStates
from msg_adapters.messages.state_messages import (
    StateEncoder,
    impairment_types,
    publish_order,
    state_qos,
    state_types,
)
from msg_adapters.realtime_loop import RealtimeLoop
from msg_adapters.recorder import Recorder, command_link_notes, sensor_stuck_notes
from msg_adapters.ros_parameters import (
    current_values,
    declare_all,
    declare_driveline,
    declare_impairments,
    plain_value,
)
from msg_adapters.ros_program import (
    EXIT_BAD_START,
    answer_own_arguments,
    create_node,
    shut_down,
    start_ros,
)
from msg_adapters.scheduling import keep_heap_resident, set_fifo_priority, set_timer_slack

NODE_NAME = "clutch_sim"
PROGRAM = "clutch_sim_node"
USAGE = """\
usage: clutch_sim_node [-h] [--ros-args ROS_ARGUMENTS ...]

The cone clutch plant as the ROS 2 node clutch_sim. On a ROS 2 Jazzy install: ros2 run
clutch_sim clutch_sim_node [--ros-args ...], or ros2 launch clutch_sim clutch_sim.launch.py
(namespace /clutch). Everything after --ros-args is ROS's:

  clutch_sim_node --ros-args --params-file config/cone_clutch.yaml -r __ns:=/clutch
  clutch_sim_node --ros-args -r __ns:=/clutch -p sim.mode:=lockstep

  --params-file FILE  the parameters: config/cone_clutch.yaml, generated from the schema,
                      lists each with its default, unit, range and meaning (installed in
                      share/clutch_sim/config)
  -p NAME:=VALUE      one parameter, e.g. sim.mode: realtime (default), lockstep, triggered
  -r __ns:=/clutch    the namespace of every topic and service (all names are relative)

Subscribes (std_msgs/Float64) normal_force, shift_force, drive_torque, load_torque, and
  joint_commands (sensor_msgs/JointState, ros2_control's).
Publishes joint_states, clutch_torque, slip, applied_normal_force, power, shift_position,
  locked, engaged, faulted, temperature, /diagnostics; /clock with sim.publish_clock.
Services (std_srvs/Trigger): ~/step (lockstep), ~/reset, ~/reset_fault, ~/trigger_fault.
A driveline's or an actuator's parameters add topics of their own; impairments add
~/impairments/dropped, ~/truth/impairments/<name> and ~/truth/states/<topic>
(docs/impairments.md). SIGINT or SIGTERM stops the node, closing its recording
(record.enabled). Reference: docs/node.md."""


class ClutchSimNode(Node):
    """Raises ParameterError from the constructor when the parameters break a rule."""

    def __init__(self, **node_options):
        super().__init__(NODE_NAME, **node_options)
        overrides = {name: p.value for name, p in self._parameter_overrides.items()}
        declare_all(self, overrides)
        self.params = validate(current_values(self, declare_driveline(self, overrides),
                                              set(overrides),
                                              declare_impairments(self, overrides)))
        self.mode = self.params["sim.mode"]
        self._refuse_unknown_overrides()
        check_impairments(self.params)  # their topics, fields and joints, by name
        # An initial state outside a table with extrapolation 'error' is refused here, at
        # start, like a bad parameter (TableRangeError), before any bag is created.
        self.session = Session(self.params)
        self.loop_health = LoopHealth(to_ns(self.session.period_s))
        self.time_offset_ns = 0  # set by start()
        self._state_encoder: StateEncoder | None = None
        self.recorder: Recorder | None = None
        self._impaired_states: ImpairedStates | None = None  # set by start() if impaired
        self.command_impairments = CommandImpairments(self.params)
        self._trigger_topic = self._checked_trigger_topic()
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for name in self.session.commands.names:
            self.create_subscription(Float64, name, self._command_callback(name), reliable)
        self.create_subscription(JointState, JOINT_COMMANDS_TOPIC, self._on_joint_commands,
                                 reliable)
        self._warned: set[str] = set()  # joint_commands' unknown names and layouts, once
        for name in foreign_command_joints(self.params):
            self.get_logger().warning(
                f"joints.effort_command_joints / position_command_joints: '{name}' is no "
                "joint of this plant: its joint_commands value is skipped")
        # A controller started after a triggered node still receives the state at t = 0 it
        # must answer (transient-local publishers).
        self._state_qos = state_qos(self.mode)
        self._state_publishers = {
            role: self.create_publisher(kind, f"~/{role}" if is_node_role(role) else role,
                                        self._state_qos)
            for role, kind in state_types(self.params).items()}
        if self.params["sim.publish_clock"]:
            self._state_publishers["clock"] = self.create_publisher(ClockMessage, "/clock",
                                                                    self._state_qos)
        # An impaired run's own topics; the exact values only with impairments.publish_truth.
        self._impairment_roles = impairment_roles(self.params)
        for role, kind in impairment_types(self.params).items():
            if role == IMPAIRMENTS_DROPPED or self.params.impairments.publish_truth:
                self._state_publishers[role] = self.create_publisher(kind, f"~/{role}",
                                                                     self._state_qos)
        self._publish_order = [(role, self._state_publishers[role])
                               for role in publish_order(self._state_publishers)]
        self._diagnostics_publisher = self.create_publisher(DiagnosticArray, "/diagnostics",
                                                            reliable)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/reset_fault", self._on_reset_fault)
        self.create_service(Trigger, "~/trigger_fault", self._on_trigger_fault)
        for clutch in self.clutch_names:  # a driveline's, each its own
            self.create_service(Trigger, f"~/{clutch}/reset_fault",
                                self._fault_service(self._on_reset_fault, clutch))
            self.create_service(Trigger, f"~/{clutch}/trigger_fault",
                                self._fault_service(self._on_trigger_fault, clutch))
        self.create_service(Trigger, "~/step", self._on_step)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(1.0, self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def start(self) -> None:
        """Just before the loop runs: the time base, the recording and the state at t = 0.
        Raises BagError when the recording asked for cannot be started."""
        # Realtime without /clock, the node stamps with its own ROS clock: its time now (the
        # loop's first period starts right after) plus the simulated time, so the run lines
        # up with the rest of the system. With /clock, and in lockstep, stamps are the
        # simulated time (docs/node.md: Time).
        with_ros_time = self.mode == "realtime" and not self.params["sim.publish_clock"]
        # The bag first: creating it is the slow part of the start, and the loop's first
        # period follows the ROS time taken after it.
        self.recorder = (self._start_recorder(deferred_time=with_ros_time)
                         if self.params["record.enabled"] else None)
        if with_ros_time:
            self.time_offset_ns = self.get_clock().now().nanoseconds
            if self.recorder is not None:
                self.recorder.start_timeline(self.time_offset_ns)
        self._state_encoder = StateEncoder(self.params, self.get_name(),
                                           with_clock=self.params["sim.publish_clock"],
                                           stamp_offset_ns=self.time_offset_ns)
        if self.params.impairments:
            self._impaired_states = ImpairedStates(self.params, self._state_encoder)
        # The exact values are encoded for the bag, and for their topics if published.
        self._impaired_truth = (self.recorder is not None
                                or self.params.impairments.publish_truth)
        # A lockstep node publishes only in answer to ~/step, so every message a controller
        # receives belongs to a call it made; a triggered one publishes it for the
        # controller's first command.
        self.tick(publish=self.mode != "lockstep")

    def _refuse_unknown_overrides(self) -> None:
        """A parameters file or -p naming no parameter is refused as the validator refuses
        it, not silently ignored (rclpy keeps overrides it was never asked to declare)."""
        for name, parameter in self._parameter_overrides.items():
            if not (self.has_parameter(name) or name.startswith("qos_overrides.")):
                raise unknown_parameter(name, parameter.value)

    def _checked_trigger_topic(self) -> str:
        """sim.trigger_topic, which must be a command topic of this plant that it takes (not
        set: its actuator's command, for a single clutch with an actuator model)."""
        topic = self.params["sim.trigger_topic"]
        commands = self.session.commands
        topics = [name for name in (*commands.names, JOINT_COMMANDS_TOPIC)
                  if name not in commands.refusals]
        if self.mode == "triggered" and topic in commands.refusals:
            raise ParameterError("sim.trigger_topic", topic, commands.refusals[topic])
        if self.mode == "triggered" and topic not in topics:
            raise ParameterError("sim.trigger_topic", topic,
                                 "must be a command topic of this plant: " + ", ".join(topics))
        return topic if self.mode == "triggered" else ""

    @property
    def clutch_names(self) -> list[str]:
        """A driveline's clutches, as listed (none for the single clutch)."""
        driveline = self.params.driveline
        return [] if driveline is None else [clutch.name for clutch in driveline.clutches]

    @property
    def stopped_reason(self) -> str:
        """Why the plant stands still until ~/reset ('' while it runs)."""
        return self.session.stopped_reason

    # Inputs -------------------------------------------------------------------------------
    def _command_callback(self, name: str):
        triggers = name == self._trigger_topic

        impaired = name in self.command_impairments.names

        def on_command(message: Float64) -> None:
            if impaired:  # through its link: judged when the link delivers it
                self.command_impairments.receive(name, message.data)
            else:
                self.session.receive(name, message.data)  # judged again when applied
                self._warn_if_rejected(name, message.data)
            if triggers:
                self.tick(commands_first=True)
        return on_command

    def _warn_if_rejected(self, name: str, value: float) -> None:
        refusal = self.session.commands.refusal(name, value)
        if refusal:
            self.get_logger().warning(
                f"rejected {name} command {value:g} ({refusal}); keeping the last good value",
                throttle_duration_sec=1.0)

    def _on_joint_commands(self, message: JointState) -> None:
        """ros2_control's commands (clutch_sim.run.joint_commands): unknown joints and a
        refused layout are warned about once each, bad values like a Float64 command's."""
        commands = read_joint_commands(self.params, message.name, message.position,
                                       message.velocity, message.effort)
        for name in commands.unknown:
            self._warn_once(f"joint {name}",
                            f"joint_commands: ignoring '{name}', no joint of this plant")
        if commands.refusal:
            self._warn_once("refusal", f"joint_commands: message refused: {commands.refusal}")
        if JOINT_COMMANDS_TOPIC in self.command_impairments.names:
            # Through its link: the values judged when the link delivers the message.
            self.command_impairments.receive(JOINT_COMMANDS_TOPIC, commands)
        else:
            self._receive_joint_commands(commands)
        if self._trigger_topic == JOINT_COMMANDS_TOPIC:
            self.tick(commands_first=True)

    def _receive_joint_commands(self, commands: JointCommands) -> None:
        for name, value in joint_inputs(self.params, self.session.plant, commands.values):
            self._warn_if_rejected(name, value)
        self.session.receive_joint_commands(commands)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    # Stepping -----------------------------------------------------------------------------
    def tick(self, periods: int = 1, publish: bool = True, commands_first: bool = False) -> None:
        """Advance `periods` publish periods, apply what arrived (before the advance with
        `commands_first`), record, publish once. A stopped plant keeps publishing its last
        finite state, stamped with the time."""
        notes = self._deliver_commands(periods, commands_first) if self.command_impairments else []
        tick = self.session.tick(periods, commands_first)
        if tick.stop:
            self.get_logger().error(f"{tick.stop}; ~/reset restarts it")
        states = self._state_encoder.encode(tick.sample, tick.actuator_speeds_m_s,
                                            tick.actuators)
        if self._impaired_states is not None:
            impaired = self._impaired_states
            states = impaired.tick(tick, states, with_truth=self._impaired_truth)
            if impaired.stuck_now:
                notes += sensor_stuck_notes(impaired.stuck_now)
        if publish:  # first: a triggered controller waits for them, the bag can wait
            for role, publisher in self._publish_order:
                if role in states:  # not a topic an impairment dropped this period
                    publisher.publish(states[role])  # bytes, as they are
        if self.recorder is not None:
            self.recorder.record_tick(tick, states, notes)

    def _deliver_commands(self, periods: int, commands_first: bool) -> list[dict]:
        """End the command links' periods this tick passes (one per period; a triggered
        tick's, applied before its advance, once) and hand what they deliver to the session;
        the bag's `command_dropped` and `sensor_stuck` notes."""
        session = self.session
        if self.mode == "triggered" and not commands_first:
            return []  # the state a triggered controller answers: no command period
        # Applied before the advance (triggered), or at each period boundary the tick passes.
        times_s = [session.time_s] if commands_first else session.boundary_times_s(periods)
        notes = []
        for time_s in times_s:
            for topic, command in self.command_impairments.period(time_s):
                if topic == JOINT_COMMANDS_TOPIC:
                    self._receive_joint_commands(command)
                else:
                    session.receive(topic, command)
                    self._warn_if_rejected(topic, command)
            notes += command_link_notes(self.command_impairments)
        return notes

    # Services: requests take effect at the next tick, like commands ----------------------
    def _on_step(self, request, response):
        if self.mode != "lockstep":
            response.success = False
            response.message = (f"sim.mode is {self.mode}: ~/step only advances a lockstep "
                                "node")
            return response
        periods = self.params["sim.periods_per_step"]
        if self.params["sim.publish_every_period"]:
            for _ in range(periods):
                self.tick()
        else:
            # What arrived applies after the first period, as in one-period steps; the rest
            # is one tick, the inputs held throughout. Only the last state is published.
            self.tick(publish=periods == 1)
            if periods > 1:
                self.tick(periods - 1)
        response.success = not self.stopped_reason
        response.message = self.stopped_reason or repr(self.session.time_s)
        return response

    def _on_reset(self, request, response):
        self.session.request(Event("reset"))
        # What waits is discarded now; a stuck_at is judged against the time the reset
        # applies at, as the state impairments and the headless run do: a triggered tick's
        # before its advance, else the next tick's.
        self.command_impairments.reset(self.session.time_s if self.mode == "triggered"
                                       else self.session.next_tick_time_s())
        response.success = True
        response.message = "initial state and no fault from the next tick; time goes on"
        return response

    @staticmethod
    def _fault_service(handler, clutch: str):
        return lambda request, response: handler(request, response, clutch)

    def _on_reset_fault(self, request, response, clutch: str = ""):
        self.session.request(Event("reset_fault", clutch=clutch))
        response.success = True
        response.message = "fault cleared from the next tick"
        return response

    def _on_trigger_fault(self, request, response, clutch: str = ""):
        refusal = self.session.fault_refusal(clutch)
        if not refusal:
            self.session.request(Event("trigger_fault", clutch=clutch))
        response.success = not refusal
        response.message = refusal or "fault fires at the next tick"
        return response

    # Parameters ---------------------------------------------------------------------------
    def _on_set_parameters(self, changes) -> SetParametersResult:
        """Validate the whole set with the changes; refuse with the validator's text."""
        values = {change.name: plain_value(change.value) for change in changes
                  if change.name in PARAMETERS_BY_NAME
                  or ((is_driveline_name(change.name) or is_impairment_name(change.name))
                      and change.value is not None)}
        impaired = any(is_impairment_name(name) for name in values)
        try:
            params = self.params.replace(values)
            if impaired:  # the live values by the start's rules, and a link to drop with
                check_impairments(params)
                self._check_links(params)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.params = params
        self.session.request(Event("parameters", values))
        if impaired:  # from the next period on
            self.command_impairments.update(self.params.impairments)
            if self._impaired_states is not None:
                self._impaired_states.impairments.update(self.params.impairments)
        return SetParametersResult(successful=True)

    def _check_links(self, params) -> None:
        """A state impairment's message link is made at start, for one with a delay or a
        drop_rate then: a live drop_rate elsewhere would drop nothing (ParameterError)."""
        linked = ({link.impairment.name for link in self._impaired_states.impairments.links}
                  if self._impaired_states is not None else set())
        for item in state_impairment_items(params):
            if item.drop_rate and item.name not in linked:
                raise ParameterError(f"impairments.{item.name}.drop_rate", item.drop_rate,
                                     "is live only on an impairment that had a delay or a "
                                     "drop_rate at start (its message link is made then): "
                                     "restart with it")

    # Diagnostics --------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        recording_error = self.recorder.error if self.recorder else ""
        message = diagnostics_message(self, self.session.last_sample,
                                      self.session.commands.health,
                                      self.loop_health, self.mode, self.stopped_reason,
                                      recording_error, self.session.last_actuators,
                                      self._impairment_statistics())
        self._diagnostics_publisher.publish(message)
        if self.recorder is not None:
            self.recorder.record_message("diagnostics", message, self.session.time_s)

    def _impairment_statistics(self) -> list[tuple[str, int, int]] | None:
        """(impairment, dropped, queue length) of each message link; None if not impaired."""
        if not self.params.impairments:
            return None
        state_links = (self._impaired_states.impairments.links
                       if self._impaired_states is not None else [])
        return [(link.impairment.name, link.dropped_count, link.queue_length)
                for link in (*state_links, *self.command_impairments.links)]

    # Recording ----------------------------------------------------------------------------
    def _start_recorder(self, deferred_time: bool) -> Recorder:
        """A Recorder for every topic this node uses (BagError if it cannot start: the node
        does not start either); with `deferred_time`, its time offset is given later
        (Recorder.start_timeline)."""
        path = self.params["record.path"] or datetime.now().strftime(
            "clutch_sim_%Y_%m_%d-%H_%M_%S")
        topics = {name: self.resolve_topic_name(name)
                  for name in (*self.session.commands.names, JOINT_COMMANDS_TOPIC)}
        topics.update({role: publisher.topic_name
                       for role, publisher in self._state_publishers.items()})
        node_path = self.get_fully_qualified_name()
        topics.update({role: f"{node_path}/{role}"
                       for role in (EVENTS_TOPIC, *self._impairment_roles)})
        topics["diagnostics"] = "/diagnostics"
        extra_types = {"diagnostics": DiagnosticArray, "clock": ClockMessage}
        recorder = Recorder(path, overwrite=self.params["record.overwrite"],
                            topic_names=topics, extra_types=extra_types, params=self.params,
                            time_offset_ns=None if deferred_time else 0,
                            state_qos=qos_profile(durability="transient_local",
                                                  depth=self._state_qos.depth),
                            run_info={"source": "node", "mode": self.mode,
                                      "command_timeout": "applies",
                                      "namespace": self.get_namespace(),
                                      "node": self.get_name()})
        self.get_logger().info(f"recording to {recorder.bag_dir}")
        return recorder

    def close_recording(self) -> None:
        if self.recorder is None:
            return
        commands = self.session.commands.health
        self.recorder.close({
            **{key: str(value) for key, value in self.loop_health.statistics().items()},
            "rejected_commands": json.dumps(commands.rejected),
            "command_timeouts": json.dumps(commands.timeouts)})
        if self.recorder.error:
            self.get_logger().error(self.recorder.error)
        else:
            self.get_logger().info(f"bag closed: {self.recorder.bag_dir}")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    answered = answer_own_arguments(PROGRAM, USAGE, argv)
    if answered is not None:
        return answered
    set_timer_slack(1)  # before rclpy.init, so the middleware's threads inherit it
    keep_heap_resident()  # before rclpy.init, so the middleware's buffers follow it too
    stop = start_ros(PROGRAM, argv)
    node = stop is not None and create_node(PROGRAM, ClutchSimNode,
                                            (ParameterError, PlantStop))
    if not node:
        return EXIT_BAD_START
    executor = EventsExecutor()
    executor.add_node(node)
    scheduling = _realtime_scheduling(node)
    settle_heap()  # shorter collection pauses
    loop = (RealtimeLoop if node.mode == "realtime" else LockstepLoop)(node, executor)
    try:
        node.start()
    except BagError as error:  # a rig that asked for a recording never runs without one
        print(f"{PROGRAM}: cannot record: {error}", file=sys.stderr)
        shut_down(executor, node)
        return EXIT_BAD_START
    node.get_logger().info(
        f"running in {node.mode} mode: step {node.params['sim.step_rate']:g} Hz, publish "
        f"{node.params['sim.publish_rate']:g} Hz{scheduling}")
    try:
        loop.run(lambda: not stop)
    finally:
        if node.mode == "realtime":
            node.get_logger().info(
                f"loop statistics {json.dumps(node.loop_health.statistics())}")
        node.close_recording()
        shut_down(executor, node)
    return 0


def _realtime_scheduling(node: ClutchSimNode) -> str:
    """SCHED_FIFO for a realtime node that asks for it (sim.realtime_priority), or a
    warning that it runs without; the scheduling as the start-up line tells it."""
    priority = node.params["sim.realtime_priority"]
    if node.mode != "realtime" or not priority:
        return ""
    if set_fifo_priority(priority):
        return f", SCHED_FIFO priority {priority}"
    node.get_logger().warning(
        f"sim.realtime_priority {priority}: SCHED_FIFO not permitted (needs root or "
        "CAP_SYS_NICE); running with normal scheduling")
    return ""


if __name__ == "__main__":
    sys.exit(main())
