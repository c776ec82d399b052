"""The clutch_sim node: the plant on ROS 2 topics, in real time or in lockstep.

A thin shell: the model (clutch_sim) does the physics, msg_adapters.messages.state_messages
builds the messages, realtime_loop and lockstep_loop tick it; this module wires
subscriptions, publishers, services and parameters, and main() picks the loop.
"""

import itertools
import json
import os
import signal
import sys
from datetime import datetime

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMessage
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.bag import BagError
from clutch_sim.config.driveline import is_driveline_name
from clutch_sim.config.parameters import ParameterError, unknown_parameter, validate
from clutch_sim.config.schema import PARAMETERS_BY_NAME
from clutch_sim.model.stop import PlantStop
from clutch_sim.run.commands import command_refusal
from clutch_sim.run.headless import settle_heap
from clutch_sim.run.loop_health import LoopHealth
from clutch_sim.run.recording_names import EVENTS_TOPIC
from clutch_sim.run.session import Event, Session
from clutch_sim.sim_time import to_ns
from msg_adapters.diagnostics import diagnostics_message
from msg_adapters.lockstep_loop import LockstepLoop
from msg_adapters.messages.state_messages import StateEncoder, state_types
from msg_adapters.realtime_loop import RealtimeLoop
from msg_adapters.recorder import Recorder
from msg_adapters.ros_parameters import (
    current_values,
    declare_all,
    declare_driveline,
    plain_value,
)
from msg_adapters.scheduling import keep_heap_resident, set_fifo_priority, set_timer_slack

NODE_NAME = "clutch_sim"


class ClutchSimNode(Node):
    """Raises ParameterError from the constructor when the parameters break a rule."""

    def __init__(self, **node_options):
        super().__init__(NODE_NAME, **node_options)
        declare_all(self)
        overrides = {name: p.value for name, p in self._parameter_overrides.items()}
        self._driveline_names = declare_driveline(self, overrides)
        self.params = validate(current_values(self, self._driveline_names, set(overrides)))
        self.mode = self.params["sim.mode"]
        self._refuse_unknown_overrides()
        # An initial state outside a table with extrapolation 'error' is refused here, at
        # start, like a bad parameter (TableRangeError), before any bag is created.
        self.session = Session(self.params)
        self.loop_health = LoopHealth(to_ns(self.session.period_s))
        self._recording_error = ""
        self._state_encoder = StateEncoder(self.params, self.get_name(),
                                           with_clock=self.params["sim.publish_clock"])
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for name in self.session.commands.names:
            self.create_subscription(Float64, name, self._command_callback(name), reliable)
        self._state_publishers = {
            topic: self.create_publisher(kind, topic, reliable)
            for topic, kind in state_types(self.params).items()}
        if self.params["sim.publish_clock"]:
            self._state_publishers["clock"] = self.create_publisher(ClockMessage, "/clock",
                                                                    reliable)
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
        self.recorder = self._start_recorder() if self.params["record.enabled"] else None
        # The state at t = 0. A lockstep node publishes only in answer to ~/step, so every
        # message a controller receives belongs to a call it made.
        self.tick(publish=self.mode == "realtime")

    def _refuse_unknown_overrides(self) -> None:
        """A parameters file or -p naming no parameter is refused as the validator refuses
        it, not silently ignored (rclpy keeps overrides it was never asked to declare)."""
        for name, parameter in self._parameter_overrides.items():
            if not (self.has_parameter(name) or name.startswith("qos_overrides.")):
                raise unknown_parameter(name, parameter.value)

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
        def on_command(message: Float64) -> None:
            self.session.receive(name, message.data)  # judged again when the tick applies it
            refusal = command_refusal(name, message.data, self.session.commands.limits)
            if refusal:
                self.get_logger().warning(
                    f"rejected {name} command {message.data:g} ({refusal}); keeping the last "
                    "good value", throttle_duration_sec=1.0)
        return on_command

    # Stepping -----------------------------------------------------------------------------
    def tick(self, periods: int = 1, publish: bool = True) -> None:
        """Advance `periods` publish periods, apply what arrived, record, publish once. A
        stopped plant keeps publishing its last finite state, stamped with the time."""
        tick = self.session.tick(periods)
        if tick.stop:
            self.get_logger().error(f"{tick.stop}; ~/reset restarts it")
        states = self._state_encoder.encode(tick.sample)
        if self.recorder is not None:
            self.recorder.record_tick(tick, states)
        if publish:
            for role, data in states.items():
                self._state_publishers[role].publish(data)  # bytes: published as they are

    # Services: requests take effect at the next tick, like commands ----------------------
    def _on_step(self, request, response):
        if self.mode != "lockstep":
            response.success = False
            response.message = "sim.mode is realtime: ~/step only advances a lockstep node"
            return response
        self.tick()
        response.success = not self.stopped_reason
        response.message = self.stopped_reason or repr(self.session.time_s)
        return response

    def _on_reset(self, request, response):
        self.session.request(Event("reset"))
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
                  or (is_driveline_name(change.name) and change.value is not None)}
        try:
            self.params = self.params.replace(values)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.session.request(Event("parameters", values))
        return SetParametersResult(successful=True)

    # Diagnostics --------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        recording_error = self.recorder.error if self.recorder else self._recording_error
        message = diagnostics_message(self, self.session.last_sample,
                                      self.session.commands.health,
                                      self.loop_health, self.mode, self.stopped_reason,
                                      recording_error)
        self._diagnostics_publisher.publish(message)
        if self.recorder is not None:
            self.recorder.record_message("diagnostics", message,
                                         to_ns(self.session.time_s))

    # Recording ----------------------------------------------------------------------------
    def _start_recorder(self):
        """A Recorder for every topic this node uses; on failure, run without recording and
        report it in the log and in diagnostics (ERROR)."""
        path = self.params["record.path"] or datetime.now().strftime(
            "clutch_sim_%Y_%m_%d-%H_%M_%S")
        topics = {name: self.resolve_topic_name(name) for name in self.session.commands.names}
        topics.update({role: publisher.topic_name
                       for role, publisher in self._state_publishers.items()})
        topics[EVENTS_TOPIC] = f"{self.get_fully_qualified_name()}/{EVENTS_TOPIC}"
        topics["diagnostics"] = "/diagnostics"
        extra_types = {"diagnostics": DiagnosticArray, "clock": ClockMessage}
        try:
            recorder = Recorder(path, overwrite=self.params["record.overwrite"],
                                topic_names=topics, extra_types=extra_types, params=self.params,
                                run_info={"source": "node", "mode": self.mode,
                                          "command_timeout": "applies",
                                          "namespace": self.get_namespace(),
                                          "node": self.get_name()})
        except (BagError, OSError) as error:
            self._recording_error = f"not recording: {error}"
            self.get_logger().error(self._recording_error)
            return None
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


def missing_params_file(argv: list[str]) -> str:
    """What is wrong with the first --params-file that cannot be read ('' if none)."""
    for option, path in itertools.pairwise(argv):
        if option == "--params-file" and not os.access(path, os.R_OK):
            reason = "does not exist" if not os.path.exists(path) else "cannot be read"
            return f"parameters file '{path}' {reason}"
    return ""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    set_timer_slack(1)  # before rclpy.init, so the middleware's threads inherit it
    keep_heap_resident()  # before rclpy.init, so the middleware's buffers follow it too
    problem = missing_params_file(argv)
    if problem:
        print(f"clutch_sim_node: {problem}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as error:  # e.g. a parameters file that is not valid YAML
        print(f"clutch_sim_node: cannot start: {str(error).split(', at ')[0]}",
              file=sys.stderr)
        return 2
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append("SIGINT"))
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    try:
        node = ClutchSimNode()
    except (ParameterError, PlantStop) as error:
        print(f"clutch_sim_node: invalid parameters: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = EventsExecutor()
    executor.add_node(node)
    scheduling = ""
    if node.mode == "realtime" and node.params["sim.realtime_priority"]:
        priority = node.params["sim.realtime_priority"]
        if set_fifo_priority(priority):
            scheduling = f", SCHED_FIFO priority {priority}"
        else:
            node.get_logger().warning(
                f"sim.realtime_priority {priority}: SCHED_FIFO not permitted (needs root or "
                "CAP_SYS_NICE); running with normal scheduling")
    settle_heap()  # shorter collection pauses
    node.get_logger().info(
        f"running in {node.mode} mode: step {node.params['sim.step_rate']:g} Hz, publish "
        f"{node.params['sim.publish_rate']:g} Hz{scheduling}")
    loop = RealtimeLoop(node, executor) if node.mode == "realtime" else LockstepLoop(node,
                                                                                      executor)
    try:
        loop.run(lambda: not stop)
    finally:
        if node.mode == "realtime":
            node.get_logger().info(
                f"loop statistics {json.dumps(node.loop_health.statistics())}")
        node.close_recording()
        executor.shutdown(timeout_sec=0.5)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
