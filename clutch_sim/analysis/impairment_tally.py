"""What an impaired run's impairments did, for review: per impairment the messages or
commands its link dropped and the times its sensor stuck, read from the bag's
`impairments/dropped` (a state topic's drops, by impairment) and its events (a command's
drops, every stuck sensor), block by block."""

from clutch_sim.analysis.recorded_run import RecordedRun, TickBlock
from clutch_sim.run.recording_names import IMPAIRMENTS_DROPPED


class ImpairmentTally:
    """Per impairment of the run's parameters, in `names` order: `dropped` (messages or
    commands) and `stuck_at_s` (each time its sensor stuck: again after a ~/reset)."""

    def __init__(self, run: RecordedRun):
        names = [item.name for item in run.params.impairments.items]
        self.dropped: dict[str, int] = dict.fromkeys(names, 0)
        self.stuck_at_s: dict[str, list[float]] = {name: [] for name in names}
        self._run = run
        self._dropped_topic = run.topic_names.get(IMPAIRMENTS_DROPPED, "")
        # The length of an `impairments/dropped` naming nothing (most of them): one that
        # names a topic is longer (the same header, one status more), so only those are
        # decoded.
        self._no_drops_length = -1

    def add(self, block: TickBlock) -> None:
        for names in block.dropped_commands.values():
            self._count(names)
        for tick, names in sorted(block.sensors_stuck.items()):
            for name in names:
                self.stuck_at_s.setdefault(name, []).append(float(block.time_s[tick]))
        if block.published is None:
            return
        for payload in block.published.dropped.values():
            if len(payload) != self._no_drops_length:
                names = [status.hardware_id for status in
                         self._run.stream.decode(self._dropped_topic, payload).status]
                if names:
                    self._count(names)
                else:
                    self._no_drops_length = len(payload)

    def _count(self, names) -> None:
        for name in names:
            self.dropped[name] = self.dropped.get(name, 0) + 1
