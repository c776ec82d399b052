"""The reviewer's summary of a recorded run."""

import json
from dataclasses import dataclass, field

from clutch_sim.analysis.recorded_run import RecordedRun
from clutch_sim.analysis.resimulate import applies_command_timeout
from clutch_sim.analysis.summary import (
    DrivelineSummaryBuilder,
    RunSummary,
    SummaryBuilder,
    format_summary,
)
from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.model.driveline import make_plant
from clutch_sim.run.commands import (
    CommandInputs,
    command_defaults,
    command_limits,
    command_refusals,
)
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC, joint_inputs
from clutch_sim.run.signals import actuator_signals
from clutch_sim.sim_time import to_s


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
class ActuatorTrace:
    """One clutch's actuator model over a recorded run, as the review figure draws it."""

    clutch: str  # '' for the single clutch, else the driveline clutch's name
    model: str  # its actuator.model: hydraulic or electromechanical
    command_name: str  # pressure_command (Pa) or position_command (m)
    time_s: list[float]
    # The command the plant held from each recorded instant on: the last one it accepted
    # (a Float64 command or a joint_commands message's).
    command: list[float]
    signals: dict[str, list[float]]  # the clutch's actuator_signals, by unprefixed name
    fill_ends_s: list[float]  # where the actuator reaches the kiss point (contact)
    first_torques_s: list[float]  # where the clutch then starts to transmit torque (engaged)


def actuator_traces(run: RecordedRun) -> list[ActuatorTrace]:
    """Every clutch with an actuator model, as listed (none for ideal actuators only). The
    end of fill is each sample at which the actuator reaches its kiss point from outside it,
    the first torque each at which the clutch becomes engaged."""
    params = run.params
    timeout_s = params["sim.command_timeout"] if applies_command_timeout(run) else 0.0
    held = CommandInputs(command_defaults(params), timeout_s, command_limits(params), tuple,
                         command_refusals(params))
    actuated = [(prefix, clutch, prefix + actuator_command(clutch))
                for prefix, clutch in clutch_prefixes(params) if actuator_command(clutch)]
    traces = [ActuatorTrace(prefix.rstrip("/"), clutch["actuator.model"],
                            actuator_command(clutch), [], [],
                            {name: [] for name in actuator_signals(clutch)}, [], [])
              for prefix, clutch, _ in actuated]
    if not traces:
        return []
    engaged: list[list[bool]] = [[] for _ in traces]
    plant = make_plant(params)  # which input each joint of a joint_commands message is
    for tick in run.ticks:
        time_s = to_s(tick.time_ns)
        for name, value in tick.commands:
            if name == JOINT_COMMANDS_TOPIC:
                for command, joint_value in joint_inputs(params, plant, value.values):
                    held.receive(command, joint_value, time_s)
            else:
                held.receive(name, value, time_s)
        if not tick.signals:
            continue
        values = dict(zip(held.names, held.inputs(time_s), strict=True))
        for trace, flags, (prefix, _, command) in zip(traces, engaged, actuated, strict=True):
            trace.time_s.append(time_s)
            trace.command.append(values[command])
            for name, series in trace.signals.items():
                series.append(tick.signals[prefix + name])
            flags.append(bool(tick.signals[prefix + "engaged"]))
    for trace, flags in zip(traces, engaged, strict=True):
        contact = [position >= kiss for position, kiss in
                   zip(trace.signals["actuator_position"], trace.signals["kiss_point"],
                       strict=True)]
        trace.fill_ends_s = _rises(trace.time_s, contact)
        trace.first_torques_s = _rises(trace.time_s, flags)
    return traces


def _rises(time_s: list[float], flags: list[bool]) -> list[float]:
    """The times at which `flags` turns true (never the first sample)."""
    return [t for t, before, now in zip(time_s[1:], flags, flags[1:], strict=False)
            if now and not before]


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
    actuators: list[ActuatorTrace] = field(default_factory=list)  # for the figure only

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
              "source": run.info.get("source", ""), "mode": run.info.get("mode", ""),
              "actuators": actuator_traces(run)}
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
