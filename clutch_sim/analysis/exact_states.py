"""The plant's exact states read back from an impaired run's bag (issue 25;
docs/recording_and_review.md, "Impaired runs").

The bag holds the state topics as published: an impaired field's value as a controller
received it, a delayed topic's message logged at the tick that sent it (holding the sample
of `delay_periods` periods before), nothing on a topic in a period it dropped. Beside them
the node records the exact values every tick, and review and re-simulation work on those:

- a topic a link delays or drops: its exact message of the tick, `truth/states/<role>`;
- an impaired field (value effects) of another topic: its `truth/impairments/<name>`;
- every other field: as published.

A tick whose every state field is known is complete (all of them, in a bag the node
finished); the others keep their commands and events but give no sample. What was
published is kept beside (PublishedStates), for re-simulation to compare bit for bit.
"""

from dataclasses import dataclass

import numpy as np

from clutch_sim.config.joints import shaft_joints
from clutch_sim.run.commands import state_impairment_items
from clutch_sim.run.impairment_run import JOINT_FIELD_SIGNALS
from clutch_sim.run.impairment_topics import JOINT_STATES, TEMPERATURE_TOPIC
from clutch_sim.run.recording_names import (
    IMPAIRMENT_TRUTH_PREFIX,
    IMPAIRMENTS_DROPPED,
    STATE_TRUTH_PREFIX,
    linked_state_roles,
)

_JOINT_FIELDS = {suffix: field for field, suffix in JOINT_FIELD_SIGNALS.items()}


@dataclass
class PublishedStates:
    """What an impaired run published at a block's ticks: per state role whether the tick
    has its message and its columns there (NaN where none; clutch_sim.bag.columns' names),
    the header stamps of its JointState and Temperature roles (ns, -1 where none), each
    impaired field's truth by impairment name (NaN where none), and the CDR bytes of the
    `impairments/dropped` message by tick index."""

    present: dict[str, np.ndarray]
    columns: dict[str, dict[str, np.ndarray]]
    stamps_ns: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    dropped: dict[int, bytes]


def published_field(params, signal: str) -> tuple[str, str]:
    """The state role and column (clutch_sim.bag.columns') that publish a signal
    (clutch_sim.run.signals' names; the single clutch's `base_effort`, as
    clutch_sim.run.impairment_run.topic_signals has it)."""
    joints = shaft_joints(params)
    if params.driveline is None:
        side, _, what = signal.partition("_")
        if side in ("base", "follower") and what in _JOINT_FIELDS:
            return JOINT_STATES, f"{_JOINT_FIELDS[what]}.{joints[side == 'follower']}"
    else:
        shaft, dot, what = signal.rpartition(".")
        if dot and shaft in joints:
            return JOINT_STATES, f"{_JOINT_FIELDS[what]}.{shaft}"
    owner, slash, name = signal.rpartition("/")
    if name == "temperature_c":
        return f"{owner}{slash}{TEMPERATURE_TOPIC}", "temperature"
    return signal, "data"


def impairment_column(item) -> str:
    """The column of an impaired field's topic that holds it."""
    if item.topic == JOINT_STATES:
        return f"{item.field}.{item.joint}"
    return "temperature" if item.topic.rpartition("/")[2] == TEMPERATURE_TOPIC else "data"


class ExactStates:
    """The exact state columns of an impaired run's ticks, batch by batch: `topics` are the
    truth topics to read beside the states, `exact()` joins them with what was published."""

    def __init__(self, params, names: dict[str, str], bag_topics):
        # truth topic -> (impairment name, role, column)
        self.truth = {names[IMPAIRMENT_TRUTH_PREFIX + item.name]:
                      (item.name, item.topic, impairment_column(item))
                      for item in state_impairment_items(params) if item.field}
        # exact copy's topic -> role, of each topic a link delays or drops
        self.copies = {names[STATE_TRUTH_PREFIX + role]: role
                       for role in linked_state_roles(params)}
        self._linked = set(self.copies.values())
        self._truth_only = {role for _, role, _ in self.truth.values()
                            if role != JOINT_STATES and role not in self._linked}
        dropped = names[IMPAIRMENTS_DROPPED]
        self.dropped_topic = dropped if dropped in bag_topics else ""
        self.topics = [topic for topic in (*self.truth, *self.copies) if topic in bag_topics] + (
            [dropped] if self.dropped_topic else [])

    def exact(self, published: PublishedStates,
              copies: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]],
              ticks: int) -> tuple[dict[str, dict[str, np.ndarray]], np.ndarray]:
        """(columns by role, complete) of a batch's `ticks` ticks, from what they published
        and each linked role's exact copy at the ticks (whether a tick has one, its columns:
        as recorded_run reads a topic; a role missing: its values unknown)."""
        columns = {role: dict(values) for role, values in published.columns.items()}
        known = {role: present.copy() for role, present in published.present.items()}
        for role in self._linked:
            known[role], columns[role] = copies.get(role, (np.zeros(ticks, bool), {}))
        for role in self._truth_only:
            known[role] = np.ones(ticks, bool)
        for name, role, column in self.truth.values():
            if role in self._linked:
                continue  # its exact copy holds the field
            exact = published.truth[name]
            columns.setdefault(role, {})[column] = exact
            known[role] = known.get(role, np.ones(ticks, bool)) & ~np.isnan(exact)
        complete = np.ones(ticks, bool)
        for values in known.values():
            complete &= values
        return columns, complete
