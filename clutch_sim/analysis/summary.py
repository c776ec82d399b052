"""Run summary built from the stream of samples: lock events, engagements, temperatures."""

from dataclasses import asdict, dataclass, field

from clutch_sim.config.driveline import Driveline
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.model.plant import Sample


@dataclass
class Engagement:
    """From the clutch starting to transmit torque while slipping to lock or release."""

    start_s: float
    lock_s: float | None = None
    end_s: float | None = None
    slip_energy_j: float = 0.0
    peak_slip_power_w: float = 0.0
    _start_heat_j: float = 0.0

    @property
    def time_to_lock_s(self) -> float | None:
        return None if self.lock_s is None else self.lock_s - self.start_s


@dataclass
class RunSummary:
    duration_s: float = 0.0
    lock_times_s: list[float] = field(default_factory=list)
    unlock_times_s: list[float] = field(default_factory=list)
    fault_times_s: list[float] = field(default_factory=list)
    fault_cleared_times_s: list[float] = field(default_factory=list)
    engagements: list[Engagement] = field(default_factory=list)
    peak_temperature_k: float = 0.0
    final_temperature_k: float = 0.0
    heat_j: float = 0.0
    final_base_speed_rad_s: float = 0.0
    final_follower_speed_rad_s: float = 0.0

    def to_dict(self) -> dict:
        result = asdict(self)
        result["engagements"] = [
            {"start_s": e.start_s, "time_to_lock_s": e.time_to_lock_s, "lock_s": e.lock_s,
             "end_s": e.end_s, "slip_energy_j": e.slip_energy_j,
             "peak_slip_power_w": e.peak_slip_power_w} for e in self.engagements]
        return result


class SummaryBuilder:
    """Feed every published sample in order; `summary` is up to date after each."""

    def __init__(self):
        self.summary = RunSummary()
        self._previous: Sample | None = None
        self._open: Engagement | None = None
        self._start_time_s = 0.0

    @property
    def duration_s(self) -> float:
        return self.summary.duration_s

    def format(self) -> str:
        return format_summary(self.summary)

    def add(self, sample: Sample) -> None:
        summary, previous = self.summary, self._previous
        if previous is None:
            self._start_time_s = sample.time_s
            summary.peak_temperature_k = sample.temperature_k
        else:
            self._note_transitions(previous, sample)
        self._track_engagement(sample)
        summary.duration_s = sample.time_s - self._start_time_s
        summary.peak_temperature_k = max(summary.peak_temperature_k, sample.temperature_k)
        summary.final_temperature_k = sample.temperature_k
        summary.heat_j = sample.heat_j
        summary.final_base_speed_rad_s = sample.base_speed_rad_s
        summary.final_follower_speed_rad_s = sample.follower_speed_rad_s
        self._previous = sample

    def _note_transitions(self, previous: Sample, sample: Sample) -> None:
        summary = self.summary
        if sample.locked and not previous.locked:
            summary.lock_times_s.append(sample.time_s)
        if previous.locked and not sample.locked:
            summary.unlock_times_s.append(sample.time_s)
        if sample.faulted and not previous.faulted:
            summary.fault_times_s.append(sample.time_s)
        if previous.faulted and not sample.faulted:
            summary.fault_cleared_times_s.append(sample.time_s)

    def _track_engagement(self, sample: Sample) -> None:
        slipping_under_load = sample.engaged and not sample.locked
        engagement = self._open
        if engagement is None:
            if slipping_under_load:
                engagement = Engagement(start_s=sample.time_s, _start_heat_j=sample.heat_j)
                self._open = engagement
                self.summary.engagements.append(engagement)
            return
        engagement.slip_energy_j = sample.heat_j - engagement._start_heat_j
        engagement.peak_slip_power_w = max(engagement.peak_slip_power_w, sample.power_w)
        if sample.locked:
            engagement.lock_s = engagement.end_s = sample.time_s
            self._open = None
        elif not sample.engaged:
            engagement.end_s = sample.time_s
            self._open = None


def format_summary(summary: RunSummary) -> str:
    """The short human-readable summary printed at the end of a run."""
    def times(values: list[float]) -> str:
        return ", ".join(f"{t:.4f} s" for t in values) or "none"

    lines = [f"duration            {summary.duration_s:.3f} s",
             f"lock at             {times(summary.lock_times_s)}",
             f"unlock at           {times(summary.unlock_times_s)}"]
    for index, e in enumerate(summary.engagements, 1):
        lock = "no lock" if e.lock_s is None else f"locked after {e.time_to_lock_s:.4f} s"
        lines.append(f"engagement {index:<8} start {e.start_s:.4f} s, {lock}, slip energy "
                     f"{e.slip_energy_j:.1f} J, peak slip power {e.peak_slip_power_w:.0f} W")
    if summary.fault_times_s:
        lines.append(f"fault at            {times(summary.fault_times_s)}")
    if summary.fault_cleared_times_s:
        lines.append(f"fault cleared at    {times(summary.fault_cleared_times_s)}")
    speeds = (f"base {summary.final_base_speed_rad_s:.3f} rad/s, "
              f"follower {summary.final_follower_speed_rad_s:.3f} rad/s")
    temperatures = (f"peak {summary.peak_temperature_k:.2f} K, "
                    f"final {summary.final_temperature_k:.2f} K")
    lines += [f"final speeds        {speeds}", f"temperature         {temperatures}",
              f"heat                {summary.heat_j:.1f} J"]
    return "\n".join(lines)


def clutch_view(sample: DrivelineSample, clutch: int, base: int, follower: int) -> Sample:
    """One driveline clutch's outputs as a single-clutch sample between its own shafts
    (`base` and `follower`: indices of the shafts in the sample)."""
    c, b, f = sample.clutches[clutch], sample.shafts[base], sample.shafts[follower]
    return Sample(sample.time_s, b.angle_rad, f.angle_rad, b.speed_rad_s, f.speed_rad_s,
                  c.slip_rad_s, c.clutch_torque_nm, c.normal_force_n, c.temperature_k,
                  c.power_w, c.heat_j, c.locked, c.engaged, c.faulted, c.shift_position_m)


class DrivelineSummaryBuilder:
    """The run summary of every clutch of a driveline, each between its own shafts."""

    def __init__(self, driveline: Driveline):
        shaft_index = {shaft.name: i for i, shaft in enumerate(driveline.shafts)}
        self.shaft_names = [shaft.name for shaft in driveline.shafts]
        self.clutches = [(clutch.name, shaft_index[clutch.base], shaft_index[clutch.follower])
                         for clutch in driveline.clutches]
        self.builders = [SummaryBuilder() for _ in driveline.clutches]
        self.final_speeds_rad_s: list[float] = []

    def add(self, sample: DrivelineSample) -> None:
        for k, (_, base, follower) in enumerate(self.clutches):
            self.builders[k].add(clutch_view(sample, k, base, follower))
        self.final_speeds_rad_s = [shaft.speed_rad_s for shaft in sample.shafts]

    @property
    def duration_s(self) -> float:
        return self.builders[0].summary.duration_s if self.builders else 0.0

    def format(self) -> str:
        speeds = ", ".join(f"{name} {speed:.3f} rad/s" for name, speed in
                           zip(self.shaft_names, self.final_speeds_rad_s, strict=True))
        lines = [f"final speeds        {speeds}"]
        for (name, base, follower), builder in zip(self.clutches, self.builders, strict=True):
            lines.append(f"clutch {name} ({self.shaft_names[base]} -> "
                         f"{self.shaft_names[follower]})")
            lines += ["  " + line for line in format_summary(builder.summary).splitlines()
                      if not line.startswith("final speeds")]
        return "\n".join(lines)
