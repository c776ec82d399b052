"""The test's side of the ROS graph: its own rclpy context on the plant's domain, raw
reliable subscriptions to every state topic, command publishers and service clients.

No executor: one rcl wait set, and messages taken as CDR bytes. rclpy's executors cost tens
of microseconds of Python per callback (bench/fixture_steps.py), and a period brings ten or
more messages; rclpy's own wait_for_message waits the same way.
"""

import os
from contextlib import contextmanager
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

import msg_adapters.ros_env  # noqa: F401  (sets AMENT_PREFIX_PATH before rclpy.init)
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.recording_names import IMPAIRMENTS_DROPPED, is_node_role
from msg_adapters.messages import cdr
from msg_adapters.testing.records import DropLog, TopicRecords

# Deep enough that nothing the node publishes is dropped before it is taken (a reader's
# history grows as needed; a deep one costs nothing until used).
STATE_DEPTH = 1_000_000
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# Heartbeats every 5 ms instead of 3 s: a command is acknowledged within milliseconds, not
# seconds (the file says why). Only for this process: ros_child_env leaves it out.
PROMPT_ACKS_PROFILE = Path(__file__).resolve().parents[1] / "fastdds_prompt_acks.xml"


@contextmanager
def _participant_settings():
    """Discovery on this machine only, and prompt acknowledgements unless the process has a
    Fast DDS profile of its own, while our participant is created (rcl and Fast DDS read
    them then; Fast DDS loads a profile once per process, at its first participant)."""
    settings = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "FASTRTPS_DEFAULT_PROFILES_FILE": os.environ.get(
                    "FASTRTPS_DEFAULT_PROFILES_FILE", str(PROMPT_ACKS_PROFILE))}
    before = {key: os.environ.get(key) for key in settings}
    os.environ.update(settings)
    try:
        yield
    finally:
        for key, value in before.items():
            if value is None:
                del os.environ[key]
            else:
                os.environ[key] = value


class PlantLink:
    """Talks to the node `<namespace>/<node_name>` on `domain_id`.

    `state_types`: state role -> message type (an impaired run's truth topics too);
    `drops`: an impaired run's DropLog, filled from `~/impairments/dropped`; `commands`: the
    Float64 command names;
    `services`: the node's std_srvs/Trigger services by relative name (e.g. 'step',
    'c1/trigger_fault'); `transient_local`: subscribe to the states transient-local, to get
    what the node published before the subscriptions matched (a triggered node's state at
    t = 0); volatile matches the node's publishers whatever their durability."""

    def __init__(self, domain_id: int, namespace: str, node_name: str,
                 state_types: dict[str, type], commands, services, transient_local: bool,
                 drops: DropLog | None = None):
        self.namespace = namespace.rstrip("/")
        self.service_prefix = f"{self.namespace}/{node_name}"
        self.context = rclpy.Context()
        with _participant_settings():
            rclpy.init(context=self.context, domain_id=domain_id, args=[],
                       signal_handler_options=SignalHandlerOptions.NO)
            self.node = Node("clutch_plant_test", context=self.context,
                             start_parameter_services=False, enable_rosout=False,
                             parameter_overrides=[Parameter("start_type_description_service",
                                                            value=False)])
        # Service clients first, state readers next, the diagnostics reader last: the node
        # discovers our readers in the order they were created, so a message on the last
        # one proves it has matched the reply readers of the services (ready()).
        self.clients = {name: self.node.create_client(Trigger, f"{self.service_prefix}/{name}")
                        for name in services}
        self.clients["set_parameters"] = self.node.create_client(
            SetParameters, f"{self.service_prefix}/set_parameters")
        durability = (DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                      else DurabilityPolicy.VOLATILE)
        state_qos = QoSProfile(depth=STATE_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                               durability=durability)
        self.records = {role: TopicRecords() for role in state_types}
        self._subscriptions = [
            (self.node.create_subscription(kind, self.topic_name(role), _unused,
                                           state_qos, raw=True), self.records[role])
            for role, kind in state_types.items()]
        self.drops = drops
        self._droppable = frozenset() if drops is None else drops.droppable
        if drops is not None:
            self._subscriptions.append((self.node.create_subscription(
                DiagnosticArray, self.topic_name(IMPAIRMENTS_DROPPED), _unused, state_qos,
                raw=True), drops))
        self.diagnostics_received = 0
        self._diagnostics = self.node.create_subscription(
            DiagnosticArray, "/diagnostics", _unused, COMMAND_QOS, raw=True)
        self.publishers = {name: self.node.create_publisher(Float64, f"{self.namespace}/{name}",
                                                            COMMAND_QOS)
                           for name in commands}
        self.publishers[JOINT_COMMANDS_TOPIC] = self.node.create_publisher(
            JointState, f"{self.namespace}/{JOINT_COMMANDS_TOPIC}", COMMAND_QOS)
        self.responses: dict[tuple[str, int], object] = {}
        self._wait_set = _rclpy.WaitSet(len(self._subscriptions) + 1, 0, 0, len(self.clients),
                                        0, 0, self.context.handle)
        readers = [*self._subscriptions, (self._diagnostics, None)]  # None: only counted
        self._readers = {sub.handle.pointer: (sub.handle, sub.msg_type, records)
                         for sub, records in readers}
        # The period's pace: joint_states, every period's last message; in an impaired run
        # ~/impairments/dropped, the one never dropped. /diagnostics: the readiness proof.
        pace = drops if drops is not None else self.records["joint_states"]
        self._pace = next(reader for reader in self._readers.values() if reader[2] is pace)
        # The others, with the role that says how far each is taken.
        roles = {id(records): role for role, records in self.records.items()}
        self._others = [(*reader, roles[id(reader[2])]) for reader in self._readers.values()
                        if reader is not self._pace and reader[2] is not None]
        self._diagnostics_reader = self._readers[self._diagnostics.handle.pointer]

    def topic_name(self, role: str) -> str:
        """A state topic's absolute name: the node's own (ground truth) under its name."""
        return (f"{self.service_prefix}/{role}" if is_node_role(role)
                else f"{self.namespace}/{role}")

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # Receiving ----------------------------------------------------------------------------
    def _target(self, role: str, newest: int) -> int:
        """The sequence number a topic has reached when the pace topic has reached `newest`:
        the same, or for a topic that drops messages where it is by the drop log's newest
        known period."""
        if role not in self._droppable:
            return newest
        return self.drops.published_by(role, self.drops.known) or 0

    def wait(self, timeout_ns: int, services=None) -> bool:
        """Wait, at most `timeout_ns`, for the pace topic (joint_states or
        ~/impairments/dropped), /diagnostics, a topic that lags behind it, or an answer of
        `services` (None: any); then take_all() takes the rest. One wake-up per period
        instead of one per message (each costs tens of microseconds). Returns whether
        anything came."""
        wait_set = self._wait_set
        wait_set.clear_entities()
        newest = self._pace[2].last_seq
        wait_set.add_subscription(self._pace[0])
        wait_set.add_subscription(self._diagnostics_reader[0])
        for handle, _, records, role in self._others:
            if records.last_seq < self._target(role, newest):
                wait_set.add_subscription(handle)
        for name in self.clients if services is None else services:
            wait_set.add_client(self.clients[name].handle)
        wait_set.wait(timeout_ns)
        return bool(wait_set.get_ready_entities("subscription")
                    or wait_set.get_ready_entities("client"))

    def take_all(self, services=None) -> None:
        """Take the pace topic, then every other topic's messages up to the period it has
        reached (so no take comes back empty when all are in), and the answers of `services`
        (None: any)."""
        self._take_messages(*self._pace)
        self._take_messages(*self._diagnostics_reader)
        newest = self._pace[2].last_seq
        for handle, kind, records, role in self._others:
            target = self._target(role, newest)
            while records.last_seq < target:
                taken = handle.take_message(kind, True)
                if taken is None:
                    break
                records.append(taken[0], taken[1]["publication_sequence_number"])
        for name in self.clients if services is None else services:
            client = self.clients[name]
            self._take_answers(name, client.handle, client.srv_type.Response)

    def _take_messages(self, handle, kind, records) -> None:
        if records is None:  # /diagnostics: counted
            while handle.take_message(kind, True) is not None:
                self.diagnostics_received += 1
            return
        while (taken := handle.take_message(kind, True)) is not None:
            records.append(taken[0], taken[1]["publication_sequence_number"])

    def _take_answers(self, name: str, handle, kind) -> None:
        while True:
            header, response = handle.take_response(kind)
            if header is None:
                return
            self.responses[(name, header.request_id.sequence_number)] = response

    # Readiness ----------------------------------------------------------------------------
    def missing(self) -> str:
        """What is not matched yet ('' once the node's side has matched ours too)."""
        services = [name for name, client in self.clients.items()
                    if not client.service_is_ready()]
        states = [sub.topic_name for sub, _ in self._subscriptions
                  if not sub.get_publisher_count()]
        commands = [pub.topic_name for pub in self.publishers.values()
                    if not pub.get_subscription_count()]
        gaps = [f"services {', '.join(services)}" if services else "",
                f"publishers of {', '.join(states)}" if states else "",
                f"subscribers of {', '.join(commands)}" if commands else "",
                "the node's first /diagnostics (its side of the services)"
                if not self.diagnostics_received else ""]
        return "; ".join(gap for gap in gaps if gap)

    # Sending ------------------------------------------------------------------------------
    def request(self, service: str, request) -> int:
        """Send a request; returns its sequence number (see `responses`)."""
        return self.clients[service].handle.send_request(request)

    def publish(self, topic: str, message, ack_timeout_s: float | None) -> bool:
        """Publish a Float64 command's value or a JointState on `topic`; whether the node
        acknowledged it within `ack_timeout_s` (None: do not wait)."""
        publisher = self.publishers[topic]
        publisher.publish(cdr.encode_float64(message) if isinstance(message, float)
                          else message)
        return ack_timeout_s is None or publisher.wait_for_all_acked(
            Duration(nanoseconds=int(ack_timeout_s * 1e9)))


def _unused(_message) -> None:
    """Subscriptions need a callback; nothing calls it (no executor)."""
