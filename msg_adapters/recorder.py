"""Recording a run into a rosbag2 bag (MCAP): every applied command and event, every
published state, and what is needed to reproduce the run.

The node calls `record_tick` from its loop and `write_pending` when it has time to spare, so
writing never delays a tick; headless runs write at once. A failing disk stops the
recording (`error` says why) but never the plant.
"""

import contextlib
import json
import shutil
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from clutch_sim import __version__
from clutch_sim.bag import BagError, BagWriter, qos_profile
from clutch_sim.config.parameters import Params
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.impairment_run import CommandImpairments
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC
from clutch_sim.run.recording_names import (
    COMMAND_DROPPED_ACTION,
    COMMAND_REJECTED_ACTION,
    EVENTS_TOPIC,
    METADATA_CLUTCHES,
    METADATA_PARAMETERS,
    METADATA_RUN,
    METADATA_SCENARIO,
    METADATA_STATISTICS,
    PLANT_STOPPED_ACTION,
    RUN_TIME_OFFSET_NS,
    SENSOR_STUCK_ACTION,
    impairment_roles,
)
from clutch_sim.run.session import Tick, TickObserver
from clutch_sim.sim_time import split_ns, to_ns
from msg_adapters.messages import cdr
from msg_adapters.messages.definitions import message_definition, type_description_hash
from msg_adapters.messages.impaired_states import ImpairedStates
from msg_adapters.messages.state_messages import StateEncoder, impairment_types, state_types

if TYPE_CHECKING:  # a type only: the node does not load re-simulation
    from clutch_sim.analysis.resimulate import RecordedCommandLinks


def type_name(message_class) -> str:
    module = message_class.__module__.split(".")[0]
    return f"{module}/msg/{message_class.__name__}"


class Recorder:
    """Owns one BagWriter. `topic_names` maps each role (command, state topic, 'events',
    optionally 'diagnostics' and 'clock') to its absolute name."""

    def __init__(self, bag_dir: str | Path, *, overwrite: bool, topic_names: dict[str, str],
                 extra_types: dict | None = None, params: Params, run_info: dict[str, str],
                 scenario_document: dict | None = None, frame_id: str = "clutch_sim",
                 time_offset_ns: int | None = 0, state_qos: dict | None = None):
        """`frame_id` is the Temperature frame of headless runs' states (see
        headless_observer). Messages are logged at the simulated time plus `time_offset_ns`
        (a realtime node's ROS time at start), which the run's metadata keeps; None: given
        by `start_timeline()` before the first tick (a realtime node takes its time once
        the bag, the slow part of its start, is ready, so its stamps are the ticks'). `state_qos`
        (clutch_sim.bag.qos_profile) is what the state topics were offered with, recorded
        for players (default: reliable, volatile, depth 10, as every other topic). Raises
        BagError when the bag cannot be created or its first records written (a bag it
        created is removed again)."""
        self._params, self._frame_id = params, frame_id
        self.time_offset_ns = time_offset_ns
        self._run_info = run_info
        self.writer = BagWriter(bag_dir, overwrite=overwrite)
        self.error = ""
        self._pending: list[tuple[int, bytes, int, int]] = []  # BagWriter.write_batch's
        with self._discarded_on_failure():
            self._start(topic_names, extra_types or {}, params, scenario_document,
                        state_qos or qos_profile(depth=10))
            if time_offset_ns is not None:
                self._add_run_record()

    def start_timeline(self, time_offset_ns: int) -> None:
        """The offset deferred at construction, and the run's metadata record with it."""
        self.time_offset_ns = time_offset_ns
        with self._discarded_on_failure():
            self._add_run_record()

    @contextlib.contextmanager
    def _discarded_on_failure(self):
        """Raise BagError for the bag's first records failing, its directory removed."""
        try:
            yield
        except OSError as error:  # e.g. a full disk: said with the bag it is about
            self._discard()
            raise BagError(f"cannot write bag {self.bag_dir}: {error.strerror}") from None
        except BaseException:
            self._discard()
            raise

    def _discard(self) -> None:
        """Remove the bag this recorder has just created, of no use once its start failed;
        closing it fails too when its writes do, which must not hide the first error."""
        with contextlib.suppress(BagError, OSError):
            self.writer.close()
        shutil.rmtree(self.bag_dir, ignore_errors=True)

    def _start(self, topic_names, extra_types, params, scenario_document, state_qos) -> None:
        states = state_types(params)
        types = {**{name: Float64 for name in command_defaults(params)},
                 JOINT_COMMANDS_TOPIC: JointState, **states, EVENTS_TOPIC: String,
                 **impairment_types(params), **extra_types}
        self._channels = {}
        published_as_states = {*states, *impairment_roles(params)}  # with the states' QoS
        for role, topic in topic_names.items():
            kind = type_name(types[role])
            offered = state_qos if role in published_as_states else qos_profile(depth=10)
            self._channels[role] = self.writer.add_topic(
                topic, kind, message_definition(kind), [offered],
                type_description_hash=type_description_hash(kind))
        self.writer.add_metadata(METADATA_PARAMETERS, {
            name: json.dumps(value) for name, value in params.to_dict().items()})
        if params.driveline is not None:
            self.writer.add_metadata(METADATA_CLUTCHES, {
                name: json.dumps(values)
                for name, values in params.driveline.resolved_clutch_values().items()})
        if scenario_document is not None:
            self.writer.add_metadata(METADATA_SCENARIO,
                                     {"yaml": yaml.safe_dump(scenario_document, sort_keys=False)})

    def _add_run_record(self) -> None:
        self.writer.add_metadata(METADATA_RUN, {
            "version": __version__, "started_at": datetime.now(UTC).isoformat(),
            RUN_TIME_OFFSET_NS: str(self.time_offset_ns), **self._run_info})

    @property
    def bag_dir(self) -> Path:
        return self.writer.bag_dir

    def record_tick(self, tick: Tick, states: dict[str, bytes], notes: list[dict] = ()) -> None:
        """Queue what a tick applied (at its time) and the states it published, `states` as
        StateEncoder.encode gives them (an impaired run's as published, with its own topics:
        ImpairedStates.period); `notes`: more payloads for the events topic (an impaired
        run's `sensor_stuck`, `command_dropped`)."""
        if self.error:
            return
        time_ns = self.time_offset_ns + to_ns(tick.time_s)
        queue, channels = self._pending, self._channels
        for event in tick.events:
            payload = {"action": event.action,
                       **({"changes": event.changes} if event.changes else {}),
                       **({"clutch": event.clutch} if event.clutch else {})}
            queue.append((channels[EVENTS_TOPIC], cdr.encode_string(json.dumps(payload)),
                          time_ns, time_ns))
        outcomes = [{"action": COMMAND_REJECTED_ACTION, "command": name,
                     **({} if value is None else {"value": repr(value)}), "reason": reason}
                    for name, value, reason in tick.rejected]
        if tick.stop:
            outcomes.append({"action": PLANT_STOPPED_ACTION, "reason": tick.stop})
        for payload in (*outcomes, *notes):
            queue.append((channels[EVENTS_TOPIC], cdr.encode_string(json.dumps(payload)),
                          time_ns, time_ns))
        for message in tick.messages:
            if message.topic == JOINT_COMMANDS_TOPIC:
                # As applied: the accepted joints with their efforts (so a non-finite one
                # never reaches the bag); a message in the plugin's layout if it were sent
                # to a node listing those joints. Empty position and velocity arrays: not
                # padded as published, which rosbags would refuse.
                names = [joint for joint, _ in (*message.efforts, *message.positions)]
                data = cdr.encode_joint_state(
                    *split_ns(time_ns), "", names,
                    positions=[position for _, position in message.positions],
                    efforts=[effort for _, effort in message.efforts], as_published=False)
            else:
                (_, value), = message.commands
                data = cdr.encode_float64(value)
            queue.append((channels[message.topic], data, time_ns, time_ns))
        for role, data in states.items():
            queue.append((channels[role], data, time_ns, time_ns))

    def headless_observer(self, links: "CommandImpairments | RecordedCommandLinks | None" = None
                          ) -> TickObserver:
        """A tick observer for runs without a node: record each tick and write it at once;
        an impaired run's as a node records it (its states as published, with their truth;
        `links` tell each tick's dropped and stuck commands: the run's command impairments,
        or a re-simulation's RecordedCommandLinks)."""
        encoder = StateEncoder(self._params, self._frame_id,
                               with_clock="clock" in self._channels,
                               stamp_offset_ns=self.time_offset_ns)
        impaired = (ImpairedStates(self._params, encoder)
                    if self._params.impairments else None)

        def record(tick: Tick) -> None:
            states = encoder.encode(tick.sample, tick.actuator_speeds_m_s, tick.actuators)
            notes = command_link_notes(links) if links else []
            if impaired is not None:
                states = impaired.tick(tick, states, with_truth=True)
                notes += sensor_stuck_notes(impaired.stuck_now)
            self.record_tick(tick, states, notes)
            self.write_pending()
        return record

    def record_message(self, role: str, message, time_s: float) -> None:
        """Queue another message (e.g. diagnostics), serialised by rclpy, logged at the
        simulated time `time_s`."""
        if not self.error:
            time_ns = self.time_offset_ns + to_ns(time_s)
            self._pending.append((self._channels[role], serialize_message(message), time_ns,
                                  time_ns))

    def write_pending(self) -> bool:
        """Write everything queued; on a write failure, stop recording. True when this
        finished a chunk (by size or by the timed flush), the writes most likely to pause."""
        pending, self._pending = self._pending, []
        if self.error:
            return False
        chunks = self.writer.chunks_finished
        try:
            self.writer.write_batch(pending)
        except (BagError, OSError) as error:
            self.error = f"recording to {self.writer.bag_dir} stopped: {error}"
        return self.writer.chunks_finished != chunks

    def close(self, statistics: dict[str, str] | None = None) -> None:
        """Write what is queued, the run statistics, and finish the bag."""
        self.write_pending()
        try:
            if statistics and not self.error:
                self.writer.add_metadata(METADATA_STATISTICS, statistics)
            self.writer.close()
        except (BagError, OSError) as error:
            self.error = self.error or f"closing {self.writer.bag_dir} failed: {error}"


def command_link_notes(links) -> list[dict]:
    """The events payloads of a command period (CommandImpairments, or a re-simulation's
    RecordedCommandLinks): each command a link dropped, each impairment whose command value
    stuck then."""
    return ([{"action": COMMAND_DROPPED_ACTION, "impairment": name} for name in links.dropped]
            + sensor_stuck_notes(links.stuck_now))


def sensor_stuck_notes(impairments: list[str]) -> list[dict]:
    """The events payloads of the named impairments' sensors sticking."""
    return [{"action": SENSOR_STUCK_ACTION, "impairment": name} for name in impairments]
