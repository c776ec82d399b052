"""The names a recording of a run uses: its topics by role and clutch_sim's metadata
records. The recorder writes them, the recorded-run reader finds them again."""

from clutch_sim.run.commands import COMMAND_NAMES
from clutch_sim.run.signals import BOOL_TOPICS, FLOAT_TOPICS

METADATA_PARAMETERS = "clutch_sim.parameters"
METADATA_SCENARIO = "clutch_sim.scenario"
METADATA_RUN = "clutch_sim.run"
METADATA_STATISTICS = "clutch_sim.statistics"
EVENTS_TOPIC = "events"
# On the events topic beside the applied requests, what the node did with its inputs (no
# inputs themselves): the plant stopped; a command was rejected (its value as text, since a
# non-finite number never goes into a bag).
PLANT_STOPPED_ACTION = "plant_stopped"
COMMAND_REJECTED_ACTION = "command_rejected"
STATE_TOPICS = ("joint_states", "temperature", *FLOAT_TOPICS, *BOOL_TOPICS)


def run_topic_names(namespace: str, node_name: str) -> dict[str, str]:
    """Absolute topic names of a run in `namespace`, keyed by role (relative name)."""
    prefix = namespace.rstrip("/")
    names = {name: f"{prefix}/{name}" for name in (*COMMAND_NAMES, *STATE_TOPICS)}
    names[EVENTS_TOPIC] = f"{prefix}/{node_name}/{EVENTS_TOPIC}"
    return names
