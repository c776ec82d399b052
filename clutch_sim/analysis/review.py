"""The reviewer's summary of a recorded run."""

import json
from dataclasses import dataclass

from clutch_sim.analysis.recorded_run import RecordedRun
from clutch_sim.analysis.summary import (
    DrivelineSummaryBuilder,
    RunSummary,
    SummaryBuilder,
    format_summary,
)


def loop_and_input_health(run: RecordedRun) -> dict:
    """Overruns, worst lateness and command timeouts: from the statistics the node writes
    when it closes the bag, else (a recovered bag) from the last recorded diagnostics."""
    statistics = run.statistics
    if statistics:
        return {"overruns": int(statistics.get("overruns", 0)),
                "worst_lateness_us": float(statistics.get("worst_lateness_us", 0.0)),
                "command_timeouts": json.loads(statistics.get("command_timeouts", "{}"))}
    health = {"overruns": 0, "worst_lateness_us": 0.0, "command_timeouts": {}}
    for recorded in run.bag.messages("/diagnostics"):
        for status in recorded.message.status:
            values = {pair.key: pair.value for pair in status.values}
            if status.name.endswith(": loop"):
                health["overruns"] = int(values.get("overruns", 0))
                health["worst_lateness_us"] = float(values.get("worst_lateness_us", 0.0))
            elif status.name.endswith(": inputs"):
                health["command_timeouts"] = {
                    key.split(".", 1)[1]: int(value) for key, value in values.items()
                    if key.startswith("timeouts.")}
    return health


@dataclass
class Review:
    """`summary` of a single-clutch run; a driveline run's is `driveline` (one summary per
    clutch, the final shaft speeds) and `summary` is None."""

    summary: RunSummary | None
    health: dict  # overruns, worst_lateness_us, command_timeouts
    rejected_commands: dict[str, int]
    source: str
    mode: str
    driveline: DrivelineSummaryBuilder | None = None

    def to_dict(self) -> dict:
        if self.driveline is None:
            plant = self.summary.to_dict()
        else:
            plant = {"duration_s": self.driveline.duration_s,
                     "final_speeds_rad_s": dict(zip(self.driveline.shaft_names,
                                                    self.driveline.final_speeds_rad_s,
                                                    strict=True)),
                     "clutches": {name: builder.summary.to_dict() for (name, _, _), builder
                                  in zip(self.driveline.clutches, self.driveline.builders,
                                         strict=True)}}
        return {**plant, **self.health, "rejected_commands": self.rejected_commands,
                "source": self.source, "mode": self.mode}

    def format(self, bag: str) -> str:
        """The summary at a glance, for the terminal."""
        rejected = ", ".join(f"{k}: {v}" for k, v in self.rejected_commands.items())
        timeouts = ", ".join(f"{k}: {v}" for k, v in self.health["command_timeouts"].items())
        overruns = (f"{self.health['overruns']} (worst lateness "
                    f"{self.health['worst_lateness_us']:.0f} us)")
        plant = (format_summary(self.summary) if self.driveline is None
                 else self.driveline.format())
        return "\n".join([
            f"bag                 {bag} ({self.source}, {self.mode})",
            plant,
            f"rejected inputs     {rejected or 'none'}",
            f"command timeouts    {timeouts or 'none'}",
            f"loop overruns       {overruns}"])


def review(run: RecordedRun) -> Review:
    common = {"health": loop_and_input_health(run), "rejected_commands": run.rejected_commands,
              "source": run.info.get("source", ""), "mode": run.info.get("mode", "")}
    driveline = run.params.driveline
    if driveline is not None:
        builder = DrivelineSummaryBuilder(driveline)
        for sample in run.driveline_samples():
            builder.add(sample)
        return Review(None, driveline=builder, **common)
    single = SummaryBuilder()
    for sample in run.samples():
        single.add(sample)
    return Review(single.summary, **common)
