"""The node's state messages as an impaired run publishes them (issue 25).

Each period the states are encoded once (StateEncoder); the value effects then write each
impaired field's value into its message's bytes (Temperature: its variance too,
noise_std^2), and each message link publishes, delays (the queued bytes keep their sample's
stamp) or drops its topic's message. Beside the states: each impaired field's exact value on
`truth/impairments/<name>` (Float64), each linked topic's exact message of the period on
`truth/states/<role>` (what review reads where the published one is late or missing), and
`impairments/dropped` (DiagnosticArray: the period's stamp, a WARN status per dropped
topic, named by the topic, its impairment as hardware_id), which is never impaired.
"""

from struct import Struct

from clutch_sim.run.impairment_run import StateImpairments
from clutch_sim.run.impairment_topics import JOINT_STATES, TEMPERATURE_TOPIC
from clutch_sim.run.recording_names import (
    IMPAIRMENTS_DROPPED,
    STATE_TRUTH_PREFIX,
    impairment_truth_roles,
)
from clutch_sim.run.session import Tick
from msg_adapters.messages import cdr
from msg_adapters.messages.state_messages import StateEncoder

WARN = 1  # diagnostic_msgs/DiagnosticStatus.WARN
_VARIANCE = Struct("<d")
# The period's stamp: the first field of a stamped message's CDR (its header's
# builtin_interfaces/Time, after the encapsulation header), taken from joint_states'.
_STAMP = Struct("<iI")
_STAMP_BYTES = slice(len(cdr.HEADER), len(cdr.HEADER) + _STAMP.size)
# A period without drops (most of them): `impairments/dropped` is the CDR header, the
# stamp and this rest, joined in a sixth of the time encoding it takes.
_NO_DROPS_TAIL = cdr.encode_diagnostic_array(0, 0)[_STAMP_BYTES.stop:]


class ImpairedStates:
    """The state impairments of a node's run on its encoded messages; also the empty
    `impairments/dropped` of a run whose impairments are all on commands."""

    def __init__(self, params, encoder: StateEncoder):
        self.impairments = StateImpairments(params)
        self._encoder = encoder
        # Where each value chain writes its value, by message: (role, [(the field's
        # Struct.pack_into, its offset, the chain's index, a Temperature's variance offset
        # or None)]), so a period copies each impaired message once; a message that is its
        # one field (Float64, Bool) is encoded from the value instead: (role, encode, index).
        patches: dict[str, list] = {}
        for index, chain in enumerate(self.impairments.chains):
            item = chain.impairment
            offset, fmt = encoder.field_layout(item.topic, item.field, item.joint)
            is_temperature = item.topic.rpartition("/")[2] == TEMPERATURE_TOPIC
            patches.setdefault(item.topic, []).append(
                (Struct(fmt).pack_into, offset, index, offset + 8 if is_temperature else None))
        self._encoded = [(role, encode, fields[0][2]) for role, fields in patches.items()
                         if len(fields) == 1 and (encode := encoder.value_encoder(role))]
        encoded = {role for role, _, _ in self._encoded}
        self._patches = [(role, fields) for role, fields in patches.items()
                         if role not in encoded]
        self.truth_roles = impairment_truth_roles(params)
        self._state_truth_roles = [STATE_TRUTH_PREFIX + topic
                                   for topic in self.impairments.link_topics]

        self.stuck_now: list[str] = []  # the impairments whose sensor stuck in the last tick

    def tick(self, tick: Tick, states: dict[str, bytes], with_truth: bool) -> dict[str, bytes]:
        """`states` (StateEncoder.encode's of this tick, changed in place) as published:
        `period()` of each period boundary a tick of several periods passed (encoded, not
        published), then of its own."""
        if not tick.earlier_periods:
            states = self.period(tick, states, with_truth)
            self.stuck_now = self.impairments.stuck_now
            return states
        stuck = []
        for earlier in tick.earlier_periods:
            if self.impairments.links:  # their queues take each period's message
                self.period(earlier, self._encoder.encode(earlier.sample,
                                                          earlier.actuator_speeds_m_s,
                                                          earlier.actuators), with_truth=False)
            else:  # the chains' holds and stuck sensors need each period's value only
                self.impairments.impair(earlier)
            stuck += self.impairments.stuck_now
        states = self.period(tick, states, with_truth)
        self.stuck_now = stuck + self.impairments.stuck_now
        return states

    def period(self, tick: Tick, states: dict[str, bytes], with_truth: bool) -> dict[str, bytes]:
        """`states` (StateEncoder.encode's of this tick, changed in place) as published this
        period: impaired, delayed or missing where dropped; then `impairments/dropped`, and
        with `with_truth` each truth role."""
        impairments = self.impairments
        topics = impairments.link_topics
        stamp = states[JOINT_STATES][_STAMP_BYTES]  # before a link delays joint_states
        exact_messages = [states[topic] for topic in topics] if with_truth else ()
        values = impairments.impair(tick)
        for role, patches in self._patches:
            buffer = bytearray(states[role])
            for pack_into, offset, index, variance_offset in patches:
                pack_into(buffer, offset, values[index])
                if variance_offset is not None:
                    noise_std = impairments.chains[index].impairment.noise_std  # live
                    _VARIANCE.pack_into(buffer, variance_offset, noise_std * noise_std)
            states[role] = bytes(buffer)
        for role, encode, index in self._encoded:
            states[role] = encode(values[index])
        dropped = impairments.send(states) if topics else ()
        if dropped:
            statuses = [(WARN, link.impairment.topic, "dropped", link.impairment.name)
                        for link in dropped]
            states[IMPAIRMENTS_DROPPED] = cdr.encode_diagnostic_array(*_STAMP.unpack(stamp),
                                                                      statuses)
        else:
            states[IMPAIRMENTS_DROPPED] = cdr.HEADER + stamp + _NO_DROPS_TAIL
        if with_truth:
            for role, exact in zip(self.truth_roles, impairments.exact, strict=True):
                states[role] = cdr.encode_float64(exact)
            states.update(zip(self._state_truth_roles, exact_messages, strict=True))
        return states
