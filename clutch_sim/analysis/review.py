"""The reviewer's summary of a recorded run, built in one streamed pass over its bag (and
what the figure draws of it, when asked)."""

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from clutch_sim.analysis.decimate import MinMaxDecimator
from clutch_sim.analysis.figure_data import ActuatorMarks, FigureRun
from clutch_sim.analysis.impairment_tally import ImpairmentTally
from clutch_sim.analysis.recorded_run import HeatTrack, RecordedRun, TickBlock, count_rejected
from clutch_sim.analysis.resimulate import applies_command_timeout
from clutch_sim.analysis.summary import (
    ClutchSeries,
    DrivelineSummaryBuilder,
    RunSummary,
    SummaryBuilder,
    format_summary,
)
from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.speed_constraints import GROUND
from clutch_sim.model.driveline import make_plant
from clutch_sim.run.commands import (
    command_defaults,
    command_limits,
    command_refusal,
    command_refusals,
)
from clutch_sim.run.joint_commands import JOINT_COMMANDS_TOPIC, joint_inputs
from clutch_sim.run.signals import KELVIN_AT_ZERO_CELSIUS


def loop_and_input_health(run: RecordedRun) -> dict:
    """Overruns, worst lateness and command timeouts: from the statistics the node writes
    when it closes the bag, else (a recovered bag) from the last recorded diagnostics."""
    statistics = run.statistics
    if statistics:
        return {"overruns": int(statistics.get("overruns", 0)),
                "worst_lateness_us": float(statistics.get("worst_lateness_us", 0.0)),
                "command_timeouts": json.loads(statistics.get("command_timeouts", "{}"))}
    health = {"overruns": 0, "worst_lateness_us": 0.0, "command_timeouts": {}}
    for _, message in run.messages("/diagnostics"):
        for status in message.status:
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
    clutch, the extremes of each spring, the final shaft speeds) and `summary` is None."""

    summary: RunSummary | None
    health: dict  # overruns, worst_lateness_us, command_timeouts
    rejected_commands: dict[str, int]
    source: str
    mode: str
    driveline: DrivelineSummaryBuilder | None = None
    missing_topics: list[str] = field(default_factory=list)  # state topics not in the bag
    figure: FigureRun | None = None  # what the figure draws, when asked for
    impairments: ImpairmentTally | None = None  # an impaired run's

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
                                         strict=True)},
                     "springs": {name: asdict(summary) for name, summary
                                 in self.driveline.spring_summaries.items()}}
        missing = {"missing_topics": self.missing_topics} if self.missing_topics else {}
        impaired = {} if self.impairments is None else {"impairments": {
            name: {"dropped": dropped, "stuck_at_s": self.impairments.stuck_at_s[name]}
            for name, dropped in self.impairments.dropped.items()}}
        return {**plant, **self.health, "rejected_commands": self.rejected_commands,
                "source": self.source, "mode": self.mode, **missing, **impaired}

    def format(self, bag: str) -> str:
        """The summary at a glance, for the terminal."""
        rejected = ", ".join(f"{k}: {v}" for k, v in self.rejected_commands.items())
        timeouts = ", ".join(f"{k}: {v}" for k, v in self.health["command_timeouts"].items())
        overruns = (f"{self.health['overruns']} (worst lateness "
                    f"{self.health['worst_lateness_us']:.0f} us)")
        plant = (format_summary(self.summary) if self.driveline is None
                 else self.driveline.format())
        missing = ([f"not in the bag       {' '.join(self.missing_topics)} (reviewed "
                    "without them)"] if self.missing_topics else [])
        return "\n".join([
            f"bag                 {bag} ({self.source}, {self.mode})", *missing,
            plant,
            f"rejected inputs     {rejected or 'none'}",
            f"command timeouts    {timeouts or 'none'}",
            f"loop overruns       {overruns}", *self._impairment_lines()])

    def _impairment_lines(self) -> list[str]:
        """An impaired run's: the summary above is of the exact run; what its links dropped
        and when its sensors stuck."""
        tally = self.impairments
        if tally is None:
            return []
        dropped = ", ".join(f"{name}: {count}" for name, count in tally.dropped.items()
                            if count)
        stuck = ", ".join(f"{name}: " + ", ".join(f"{t:.4f}" for t in times) + " s"
                          for name, times in tally.stuck_at_s.items() if times)
        return [f"impaired run        {', '.join(tally.dropped)} (the summary above is of "
                "the exact run)",
                f"dropped messages    {dropped or 'none'}",
                f"stuck sensors       {stuck or 'none'}"]


def review(run: RecordedRun, *, figure: bool = False,
           progress: Callable[[float], None] | None = None) -> Review:
    """The run's summary in one pass over its bag; with `figure`, also what the review
    figure draws (decimated signals, actuator marks). `progress(simulated_s)`."""
    params = run.params
    driveline = params.driveline
    summaries = _Summaries(run)
    rejected: dict[str, int] = {}
    drawing = _FigureBuilder(run) if figure else None
    tally = ImpairmentTally(run) if params.impairments else None
    for block in run.blocks(progress):
        summaries.add(block)
        count_rejected(block, rejected)
        if drawing:
            drawing.add(block)
        if tally is not None:
            tally.add(block)
    review_ = Review(None if driveline else summaries.single.summary,
                     loop_and_input_health(run), rejected, run.info.get("source", ""),
                     run.info.get("mode", ""),
                     driveline=summaries.driveline, missing_topics=run.missing_topics,
                     impairments=tally)
    if drawing:
        review_.figure = drawing.finish(summaries)
    return review_


class _Summaries:
    """The summary of every clutch and spring, fed block by block (recorded ticks only)."""

    def __init__(self, run: RecordedRun):
        self._params = run.params
        driveline = self._params.driveline
        self.single = SummaryBuilder() if driveline is None else None
        self.driveline = None if driveline is None else DrivelineSummaryBuilder(driveline)
        self._heats = [HeatTrack(clutch) for _, clutch in clutch_prefixes(self._params)]

    def add(self, block: TickBlock) -> None:
        recorded = block.complete
        if not recorded.any():
            return
        values = block.signals
        driveline = self._params.driveline
        if driveline is None:
            self.single.add_block(self._series(block, "", self._heats[0], "base_speed",
                                               "follower_speed"))
            return
        series = [self._series(block, f"{clutch.name}/", heat, _speed_signal(clutch.base),
                               _speed_signal(clutch.follower))
                  for clutch, heat in zip(driveline.clutches, self._heats, strict=True)]
        springs = [(values[f"{spring.name}/torque"][recorded],
                    values[f"{spring.name}/twist"][recorded]) for spring in driveline.springs]
        last = np.flatnonzero(recorded)[-1]
        self.driveline.add_block(series, [float(values[f"{s.name}.speed"][last])
                                          for s in driveline.shafts], springs)

    @staticmethod
    def _series(block: TickBlock, prefix: str, heat: HeatTrack, base_speed: str | None,
                follower_speed: str | None) -> ClutchSeries:
        """A clutch's series; the speeds' signals None for ground (at rest)."""
        values, recorded = block.signals, block.complete

        def speed(signal: str | None) -> np.ndarray:
            return np.zeros(int(recorded.sum())) if signal is None else values[signal][recorded]

        temperature_k = values[prefix + "temperature_c"] + KELVIN_AT_ZERO_CELSIUS
        heat_j = heat.add(block.time_ns, values[prefix + "power"], temperature_k, recorded)
        return ClutchSeries(block.time_s[recorded], values[prefix + "locked"][recorded] > 0.5,
                            values[prefix + "engaged"][recorded] > 0.5,
                            values[prefix + "faulted"][recorded] > 0.5,
                            temperature_k[recorded], heat_j[recorded],
                            values[prefix + "power"][recorded],
                            speed(base_speed), speed(follower_speed))


def _speed_signal(shaft: str) -> str | None:
    """The speed signal of a clutch's end: a shaft's, None for ground."""
    return None if shaft == GROUND else f"{shaft}.speed"


class _HeldCommands:
    """The actuator command each clutch's model held at every tick: the last accepted
    value, or its default once older than the node's command timeout."""

    def __init__(self, run: RecordedRun, names: list[str]):
        params = run.params
        self._names = names
        self._defaults = command_defaults(params)
        self._limits = command_limits(params)
        self._refusals = command_refusals(params)
        self._timeout_s = params["sim.command_timeout"] if applies_command_timeout(run) else 0.0
        self._last: dict[str, tuple[float, float]] = {}  # name -> (time_s, value) accepted
        self._plant = make_plant(params)  # which input each joint of joint_commands is
        self._params = params

    def values(self, block: TickBlock) -> dict[str, np.ndarray]:
        time_s = block.time_s
        arrivals: dict[str, list[tuple[int, float]]] = {name: [] for name in self._names}
        for tick, commands in sorted(block.commands.items()):
            for name, value in commands:
                pairs = (joint_inputs(self._params, self._plant, value.values)
                         if name == JOINT_COMMANDS_TOPIC else [(name, value)])
                for command, command_value in pairs:
                    if command in arrivals and not command_refusal(
                            command, command_value, self._limits, self._refusals):
                        arrivals[command].append((tick, command_value))
        return {name: self._held(name, time_s, arrivals[name]) for name in self._names}

    def _held(self, name: str, time_s: np.ndarray, arrivals: list) -> np.ndarray:
        times = [time_s[tick] for tick, _ in arrivals]
        values = [value for _, value in arrivals]
        if name in self._last:
            times.insert(0, self._last[name][0])
            values.insert(0, self._last[name][1])
        held = np.full(len(time_s), self._defaults[name])
        if not times:
            return held
        times_s, values = np.array(times), np.array(values)
        latest = np.searchsorted(times_s, time_s, side="right") - 1
        fresh = latest >= 0
        if self._timeout_s > 0.0:
            fresh &= time_s - times_s[np.maximum(latest, 0)] <= self._timeout_s
        held[fresh] = values[latest[fresh]]
        self._last[name] = (float(times_s[-1]), float(values[-1]))
        return held


class _FigureBuilder:
    """What the review figure draws, gathered block by block: every signal decimated over
    the bag's time span, the held actuator commands, and where each actuator reaches its
    kiss point and its clutch starts to transmit torque."""

    def __init__(self, run: RecordedRun):
        self._run = run
        self._decimator = MinMaxDecimator(*run.span_s)
        self._actuated = [(prefix, clutch) for prefix, clutch in clutch_prefixes(run.params)
                          if actuator_command(clutch)]
        self._held = _HeldCommands(run, [prefix + actuator_command(clutch)
                                         for prefix, clutch in self._actuated])
        self._marks = [ActuatorMarks(prefix.rstrip("/"), clutch["actuator.model"],
                                     actuator_command(clutch), [], [])
                       for prefix, clutch in self._actuated]
        self._before: dict[str, bool] = {}  # a flag's last recorded value
        self._events: list[tuple[float, str]] = []

    def add(self, block: TickBlock) -> None:
        recorded = block.complete
        time_s = block.time_s[recorded]
        values = {name: series[recorded] for name, series in block.signals.items()}
        held = self._held.values(block)
        for (prefix, clutch), marks in zip(self._actuated, self._marks, strict=True):
            values[prefix + "command"] = held[prefix + actuator_command(clutch)][recorded]
            contact = values[prefix + "actuator_position"] >= values[prefix + "kiss_point"]
            marks.fill_ends_s += self._rises(prefix + "contact", contact, time_s)
            marks.first_torques_s += self._rises(prefix + "engaged",
                                                 values[prefix + "engaged"] > 0.5, time_s)
        self._decimator.add(time_s, values)
        for tick, events in sorted(block.events.items()):
            self._events += [(float(block.time_s[tick]), event.action) for event in events]

    def _rises(self, flag: str, values: np.ndarray, time_s: np.ndarray) -> list[float]:
        """Where `values` turns true (never at the run's first sample)."""
        if not len(values):
            return []
        before = np.concatenate(([self._before.get(flag, bool(values[0]))], values[:-1]))
        self._before[flag] = bool(values[-1])
        return time_s[values & ~before].tolist()

    def finish(self, summaries: _Summaries) -> FigureRun:
        run = self._run
        if summaries.driveline is None:
            by_clutch = {"": summaries.single.summary}
        else:
            by_clutch = {name: builder.summary for (name, _, _), builder in
                         zip(summaries.driveline.clutches, summaries.driveline.builders,
                             strict=True)}
        return FigureRun(run.bag_dir.name, run.params, self._decimator, by_clutch,
                         self._marks, self._events)
