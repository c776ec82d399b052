"""The names a recording of a run uses: its topics by role and clutch_sim's metadata
records. The recorder writes them, the recorded-run reader finds them again."""

from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.run.commands import COMMAND_NAMES, command_defaults, state_impairment_items
from clutch_sim.run.signals import (
    BOOL_TOPICS,
    FLOAT_TOPICS,
    TRUTH_PREFIX,
    actuator_role,
    actuator_signals,
    spring_roles,
)

METADATA_PARAMETERS = "clutch_sim.parameters"
METADATA_SCENARIO = "clutch_sim.scenario"
METADATA_RUN = "clutch_sim.run"
METADATA_STATISTICS = "clutch_sim.statistics"
METADATA_CLUTCHES = "clutch_sim.clutches"  # a driveline's resolved values per clutch
# In the run record: what was added to the simulated time to log and stamp the messages
# (integer ns: a realtime node's ROS time at start, else 0). Readers subtract it in integers
# before any float conversion: at 1.7e9 s a double resolves only about 0.24 us.
RUN_TIME_OFFSET_NS = "time_offset_ns"
EVENTS_TOPIC = "events"
# On the events topic beside the applied requests, what the node did with its inputs (no
# inputs themselves): the plant stopped; a command was rejected (its value as text, since a
# non-finite number never goes into a bag).
PLANT_STOPPED_ACTION = "plant_stopped"
COMMAND_REJECTED_ACTION = "command_rejected"
# Impairments (docs/impairments.md): a sensor stuck, a received command dropped by its link.
SENSOR_STUCK_ACTION = "sensor_stuck"
COMMAND_DROPPED_ACTION = "command_dropped"
# The exact value of each impaired state field (std_msgs/Float64), the exact message of each
# state topic a link delays or drops (its own type), and each period the state topics it
# dropped (diagnostic_msgs/DiagnosticArray), the node's own topics.
IMPAIRMENT_TRUTH_PREFIX = f"{TRUTH_PREFIX}impairments/"
STATE_TRUTH_PREFIX = f"{TRUTH_PREFIX}states/"
IMPAIRMENTS_DROPPED = "impairments/dropped"
STATE_TOPICS = ("joint_states", "temperature", *FLOAT_TOPICS, *BOOL_TOPICS)
CLUTCH_STATE_TOPICS = tuple(topic for topic in STATE_TOPICS if topic != "joint_states")


def state_roles(params=None) -> tuple[str, ...]:
    """The state topics of a plant by role (relative name): the single clutch's, or a
    driveline's joint_states and `<clutch>/<topic>` per clutch; then each actuator model's
    signals (clutch_sim.run.signals.actuator_role: ground truth under `truth/`, the node's
    own topics); then a driveline's `<spring>/torque` and `<spring>/twist` per spring."""
    if params is None:
        return STATE_TOPICS
    actuators = tuple(actuator_role(prefix, signal) for prefix, clutch in clutch_prefixes(params)
                      for signal in actuator_signals(clutch))
    driveline = params.driveline
    if driveline is None:
        return STATE_TOPICS + actuators
    return ("joint_states", *(f"{clutch.name}/{topic}" for clutch in driveline.clutches
                              for topic in CLUTCH_STATE_TOPICS), *actuators,
            *spring_roles(driveline))


def is_node_role(role: str) -> bool:
    """Whether the role is a topic of the node's own namespace (~/...)."""
    return role in (EVENTS_TOPIC, IMPAIRMENTS_DROPPED) or role.startswith(TRUTH_PREFIX)


def impairment_truth_roles(params) -> tuple[str, ...]:
    """`truth/impairments/<name>` of each impairment of a state field, in `names` order."""
    return tuple(IMPAIRMENT_TRUTH_PREFIX + item.name for item in state_impairment_items(params)
                 if item.field)


def linked_state_roles(params) -> tuple[str, ...]:
    """The state topics whose messages an impairment delays or drops, in `names` order."""
    return tuple(item.topic for item in state_impairment_items(params)
                 if item.has_message_effects)


def state_truth_roles(params) -> tuple[str, ...]:
    """`truth/states/<role>` of each state topic an impairment delays or drops: every
    period's exact message, for review (linked_state_roles' order)."""
    return tuple(STATE_TRUTH_PREFIX + role for role in linked_state_roles(params))


def impairment_roles(params) -> tuple[str, ...]:
    """The topics an impaired run adds (none without impairments): each impaired state
    field's truth, each delayed or dropping state topic's, then `impairments/dropped`."""
    if not params.impairments:
        return ()
    return (*impairment_truth_roles(params), *state_truth_roles(params), IMPAIRMENTS_DROPPED)


def run_topic_names(namespace: str, node_name: str, params=None) -> dict[str, str]:
    """Absolute topic names of a run in `namespace`, keyed by role (relative name); the
    single clutch's without `params`."""
    prefix = namespace.rstrip("/")
    commands = COMMAND_NAMES if params is None else tuple(command_defaults(params))
    names = {name: f"{prefix}/{node_name}/{name}" if is_node_role(name) else f"{prefix}/{name}"
             for name in (*commands, *state_roles(params), EVENTS_TOPIC)}
    return names


def clutch_status_name(node_path: str, clutch_name: str = "") -> str:
    """The /diagnostics status of a clutch, as the node sends it and a layout selects it:
    `<node>: clutch`, a driveline clutch's `<node>: clutch <name>`."""
    return f"{node_path}: clutch" + (f" {clutch_name}" if clutch_name else "")
