"""The names a recording of a run uses: its topics by role and clutch_sim's metadata
records. The recorder writes them, the recorded-run reader finds them again."""

from clutch_sim.run.commands import COMMAND_NAMES, command_defaults
from clutch_sim.run.signals import BOOL_TOPICS, FLOAT_TOPICS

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
STATE_TOPICS = ("joint_states", "temperature", *FLOAT_TOPICS, *BOOL_TOPICS)
CLUTCH_STATE_TOPICS = tuple(topic for topic in STATE_TOPICS if topic != "joint_states")


def state_roles(params=None) -> tuple[str, ...]:
    """The state topics of a plant by role (relative name): the single clutch's, or a
    driveline's joint_states and `<clutch>/<topic>` per clutch."""
    if params is None or params.driveline is None:
        return STATE_TOPICS
    return ("joint_states", *(f"{clutch.name}/{topic}" for clutch in params.driveline.clutches
                              for topic in CLUTCH_STATE_TOPICS))


def run_topic_names(namespace: str, node_name: str, params=None) -> dict[str, str]:
    """Absolute topic names of a run in `namespace`, keyed by role (relative name); the
    single clutch's without `params`."""
    prefix = namespace.rstrip("/")
    commands = COMMAND_NAMES if params is None else tuple(command_defaults(params))
    names = {name: f"{prefix}/{name}" for name in (*commands, *state_roles(params))}
    names[EVENTS_TOPIC] = f"{prefix}/{node_name}/{EVENTS_TOPIC}"
    return names
