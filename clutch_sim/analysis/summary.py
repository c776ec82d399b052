"""Run summary built from the stream of samples: lock events, engagements, temperatures,
and a driveline's spring torques and twists."""

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from clutch_sim.config.driveline import Driveline
from clutch_sim.config.speed_constraints import GROUND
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


@dataclass
class ClutchSeries:
    """One clutch's samples of a block, as arrays of equal length."""

    time_s: np.ndarray
    locked: np.ndarray  # bool
    engaged: np.ndarray  # bool
    faulted: np.ndarray  # bool
    temperature_k: np.ndarray
    heat_j: np.ndarray
    power_w: np.ndarray
    base_speed_rad_s: np.ndarray
    follower_speed_rad_s: np.ndarray

    @classmethod
    def of(cls, samples: list[Sample]) -> "ClutchSeries":
        return cls(*(np.array([getattr(sample, name) for sample in samples])
                     for name in cls.__dataclass_fields__))


class SummaryBuilder:
    """Feed the published samples in order, a block of arrays at a time (`add_block`) or one
    by one (`add`, buffered into blocks); `summary` is up to date whenever it is read."""

    BUFFERED_SAMPLES = 4096

    def __init__(self):
        self._summary = RunSummary()
        self._started = False
        self._start_time_s = 0.0
        self._flags = {"locked": False, "faulted": False, "slipping": False}
        self._open: Engagement | None = None
        self._buffer: list[Sample] = []

    @property
    def summary(self) -> RunSummary:
        self._flush()
        return self._summary

    @property
    def duration_s(self) -> float:
        return self.summary.duration_s

    def format(self) -> str:
        return format_summary(self.summary)

    def add(self, sample: Sample) -> None:
        self._buffer.append(sample)
        if len(self._buffer) >= self.BUFFERED_SAMPLES:
            self._flush()

    def _flush(self) -> None:
        if self._buffer:
            samples, self._buffer = self._buffer, []
            self.add_block(ClutchSeries.of(samples))

    def add_block(self, series: ClutchSeries) -> None:
        if not len(series.time_s):
            return
        self._flush()
        summary = self._summary
        if not self._started:
            self._started = True
            self._start_time_s = float(series.time_s[0])
            summary.peak_temperature_k = float(series.temperature_k[0])
            self._flags["locked"] = bool(series.locked[0])
            self._flags["faulted"] = bool(series.faulted[0])
        time_s = series.time_s
        summary.lock_times_s += self._rises("locked", series.locked, time_s)
        summary.unlock_times_s += self._falls("locked", series.locked, time_s)
        summary.fault_times_s += self._rises("faulted", series.faulted, time_s)
        summary.fault_cleared_times_s += self._falls("faulted", series.faulted, time_s)
        self._flags["locked"], self._flags["faulted"] = (bool(series.locked[-1]),
                                                         bool(series.faulted[-1]))
        self._track_engagements(series)
        summary.duration_s = float(time_s[-1]) - self._start_time_s
        # fmax: a NaN sample is passed over, as a comparison one sample at a time does
        summary.peak_temperature_k = max(summary.peak_temperature_k,
                                         float(np.fmax.reduce(series.temperature_k)))
        summary.final_temperature_k = float(series.temperature_k[-1])
        summary.heat_j = float(series.heat_j[-1])
        summary.final_base_speed_rad_s = float(series.base_speed_rad_s[-1])
        summary.final_follower_speed_rad_s = float(series.follower_speed_rad_s[-1])

    def _changes(self, flag: str, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices where `values` turns true and where it turns false, the flag's last value
        before the block counted."""
        values = values.astype(bool)
        before = np.concatenate(([self._flags[flag]], values[:-1]))
        return np.flatnonzero(values & ~before), np.flatnonzero(before & ~values)

    def _rises(self, flag: str, values: np.ndarray, time_s: np.ndarray) -> list[float]:
        return time_s[self._changes(flag, values)[0]].tolist()

    def _falls(self, flag: str, values: np.ndarray, time_s: np.ndarray) -> list[float]:
        return time_s[self._changes(flag, values)[1]].tolist()

    def _track_engagements(self, series: ClutchSeries) -> None:
        """An engagement is a run of samples slipping under load (engaged, not locked): it
        starts at the run's first sample and ends at the first sample after it (locked
        there: it locked; else released); its slip energy is the heat from its start on,
        its peak slip power the largest power after its first sample."""
        slipping = series.engaged.astype(bool) & ~series.locked.astype(bool)
        starts, ends = self._changes("slipping", slipping)
        self._flags["slipping"] = bool(slipping[-1])
        ends = ends.tolist()
        if self._open is not None:  # continues from the previous block
            self._extend(self._open, series, 0, ends.pop(0) if ends else None)
        for start, end in zip(starts.tolist(), ends + [None] * (len(starts) - len(ends)),
                              strict=True):
            engagement = Engagement(start_s=float(series.time_s[start]),
                                    _start_heat_j=float(series.heat_j[start]))
            self._summary.engagements.append(engagement)
            self._extend(engagement, series, start + 1, end)

    def _extend(self, engagement: Engagement, series: ClutchSeries, first: int,
                end: int | None) -> None:
        """Samples first..end (to the block's last if `end` is None) of an engagement."""
        last = len(series.time_s) - 1 if end is None else end
        if first <= last:
            engagement.slip_energy_j = float(series.heat_j[last]) - engagement._start_heat_j
            engagement.peak_slip_power_w = max(
                engagement.peak_slip_power_w, float(np.fmax.reduce(series.power_w[first:last + 1])))
        if end is None:
            self._open = engagement
            return
        engagement.end_s = float(series.time_s[end])
        if series.locked[end]:
            engagement.lock_s = engagement.end_s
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


def clutch_view(sample: DrivelineSample, clutch: int, base: int | None,
                follower: int | None) -> Sample:
    """One driveline clutch's outputs as a single-clutch sample between its own shafts
    (`base` and `follower`: indices of the shafts in the sample; None: ground, at rest)."""
    c = sample.clutches[clutch]
    (base_angle, base_speed), (follower_angle, follower_speed) = (
        (0.0, 0.0) if i is None else sample.shafts[i][:2] for i in (base, follower))
    return Sample(sample.time_s, base_angle, follower_angle, base_speed, follower_speed,
                  c.slip_rad_s, c.clutch_torque_nm, c.normal_force_n, c.temperature_k,
                  c.power_w, c.heat_j, c.locked, c.engaged, c.faulted, c.shift_position_m)


@dataclass
class SpringSummary:
    """A spring's extremes over the run (None before any sample)."""

    peak_torque_nm: float | None = None  # the largest |torque| on its follower
    min_twist_rad: float | None = None
    max_twist_rad: float | None = None

    def add(self, torque_nm: float, twist_rad: float) -> None:
        """One (finite) sample."""
        self._extend(abs(torque_nm), twist_rad, twist_rad)

    def add_block(self, torque_nm: np.ndarray, twist_rad: np.ndarray) -> None:
        """A block of samples; NaN (a topic not in the bag) is passed over."""
        if len(torque_nm):
            self._extend(float(np.fmax.reduce(np.abs(torque_nm))),
                         float(np.fmin.reduce(twist_rad)), float(np.fmax.reduce(twist_rad)))

    def _extend(self, peak_nm: float, low_rad: float, high_rad: float) -> None:
        if math.isnan(peak_nm) or math.isnan(low_rad):
            return
        if self.peak_torque_nm is None:
            self.peak_torque_nm, self.min_twist_rad, self.max_twist_rad = (peak_nm, low_rad,
                                                                           high_rad)
            return
        self.peak_torque_nm = max(self.peak_torque_nm, peak_nm)
        self.min_twist_rad = min(self.min_twist_rad, low_rad)
        self.max_twist_rad = max(self.max_twist_rad, high_rad)

    def format(self) -> str:
        if self.peak_torque_nm is None:
            return "no samples"
        return (f"peak |torque| {self.peak_torque_nm:.1f} N m, twist {self.min_twist_rad:.5f} "
                f"to {self.max_twist_rad:.5f} rad")


class DrivelineSummaryBuilder:
    """The run summary of every clutch of a driveline, each between its own shafts (or
    ground), and the extremes of every spring."""

    def __init__(self, driveline: Driveline):
        shaft_index = {shaft.name: i for i, shaft in enumerate(driveline.shafts)}
        self.shaft_names = [shaft.name for shaft in driveline.shafts]
        # (name, base, follower): indices into the shafts, None for ground.
        self.clutches = [(clutch.name, shaft_index.get(clutch.base),
                          shaft_index.get(clutch.follower)) for clutch in driveline.clutches]
        self.builders = [SummaryBuilder() for _ in driveline.clutches]
        self.springs = {spring.name: (spring.base, spring.follower)
                        for spring in driveline.springs}
        self.spring_summaries = {name: SpringSummary() for name in self.springs}
        self.final_speeds_rad_s: list[float] = []

    def add(self, sample: DrivelineSample) -> None:
        for k, (_, base, follower) in enumerate(self.clutches):
            self.builders[k].add(clutch_view(sample, k, base, follower))
        for summary, spring in zip(self.spring_summaries.values(), sample.springs, strict=True):
            summary.add(spring.torque_nm, spring.twist_rad)
        self.final_speeds_rad_s = [shaft.speed_rad_s for shaft in sample.shafts]

    def add_block(self, clutches: list[ClutchSeries], final_speeds_rad_s: list[float],
                  springs: list[tuple[np.ndarray, np.ndarray]] = ()) -> None:
        """A block of every clutch's series (as listed; speeds of its own shafts) and of
        every spring's (torque, twist), as listed."""
        for builder, series in zip(self.builders, clutches, strict=True):
            builder.add_block(series)
        for summary, (torque_nm, twist_rad) in zip(self.spring_summaries.values(), springs,
                                                   strict=True):
            summary.add_block(torque_nm, twist_rad)
        self.final_speeds_rad_s = final_speeds_rad_s

    @property
    def duration_s(self) -> float:
        return self.builders[0].summary.duration_s if self.builders else 0.0

    def format(self) -> str:
        speeds = ", ".join(f"{name} {speed:.3f} rad/s" for name, speed in
                           zip(self.shaft_names, self.final_speeds_rad_s, strict=True))
        lines = [f"final speeds        {speeds}"]
        for (name, base, follower), builder in zip(self.clutches, self.builders, strict=True):
            lines.append(f"clutch {name} ({self._end_name(base)} -> "
                         f"{self._end_name(follower)})")
            lines += ["  " + line for line in format_summary(builder.summary).splitlines()
                      if not line.startswith("final speeds")]
        for name, (base, follower) in self.springs.items():
            lines.append(f"spring {name} ({base} -> {follower})")
            lines.append(f"  {self.spring_summaries[name].format()}")
        return "\n".join(lines)

    def _end_name(self, shaft: int | None) -> str:
        return GROUND if shaft is None else self.shaft_names[shaft]
