"""A run's metrics, gathered tick by tick: the summary's where it computes the same thing
(first lock, heat, peak temperature, final speeds), and the slip and torque extremes."""

from clutch_sim.analysis.summary import DrivelineSummaryBuilder, SummaryBuilder
from clutch_sim.config.driveline import Driveline
from clutch_sim.config.parameters import Params
from clutch_sim.run.session import Tick

SINGLE_SHAFTS = ("base", "follower")
# Metrics of each clutch (a driveline's as <clutch>.<metric>), in column order.
CLUTCH_METRICS = ("lock_time", "heat", "peak_temperature", "max_slip", "peak_torque_rate")


def metric_columns(metrics: tuple[str, ...], driveline: Driveline | None) -> list[str]:
    """The table's metric columns, in the order of `metrics`: a single clutch's by name, a
    driveline's per clutch; final_speeds as <shaft>.final_speed."""
    clutches = [""] if driveline is None else [f"{c.name}." for c in driveline.clutches]
    shafts = SINGLE_SHAFTS if driveline is None else [s.name for s in driveline.shafts]
    columns = []
    for metric in metrics:
        if metric in CLUTCH_METRICS:
            columns += [f"{prefix}{metric}" for prefix in clutches]
        elif metric == "final_speeds":
            columns += [f"{shaft}.final_speed" for shaft in shafts]
        else:
            columns.append(metric)
    return columns


class ClutchExtremes:
    """The largest |slip| and |d torque / dt| between consecutive published samples."""

    def __init__(self, period_s: float):
        self.period_s = period_s
        self.max_slip_rad_s = 0.0
        self.peak_torque_rate_nm_s = 0.0
        self._last_torque_nm: float | None = None

    def add(self, slip_rad_s: float, torque_nm: float) -> None:
        self.max_slip_rad_s = max(self.max_slip_rad_s, abs(slip_rad_s))
        if self._last_torque_nm is not None:
            rate = abs(torque_nm - self._last_torque_nm) / self.period_s
            self.peak_torque_rate_nm_s = max(self.peak_torque_rate_nm_s, rate)
        self._last_torque_nm = torque_nm


class RunMetrics:
    """A tick observer; `values(stopped)` is the row's metric cells (column -> value, None
    for a metric that does not apply: a clutch that never locked has no lock_time)."""

    def __init__(self, params: Params, metrics: tuple[str, ...]):
        self.metrics = metrics
        self.driveline = params.driveline
        period_s = 1.0 / params["sim.publish_rate"]
        if self.driveline is None:
            self.summary = SummaryBuilder()
            self.extremes = [ClutchExtremes(period_s)]
        else:
            self.summary = DrivelineSummaryBuilder(self.driveline)
            self.extremes = [ClutchExtremes(period_s) for _ in self.driveline.clutches]

    def __call__(self, tick: Tick) -> None:
        sample = tick.sample
        self.summary.add(sample)
        if self.driveline is None:
            self.extremes[0].add(sample.slip_rad_s, sample.clutch_torque_nm)
        else:
            for extremes, clutch in zip(self.extremes, sample.clutches, strict=True):
                extremes.add(clutch.slip_rad_s, clutch.clutch_torque_nm)

    def values(self, stopped: bool) -> dict[str, object]:
        if self.driveline is None:
            summaries = [self.summary.summary]
            speeds = [summaries[0].final_base_speed_rad_s,
                      summaries[0].final_follower_speed_rad_s]
        else:
            summaries = [builder.summary for builder in self.summary.builders]
            speeds = self.summary.final_speeds_rad_s
        per_clutch = [_clutch_values(summary, extremes)
                      for summary, extremes in zip(summaries, self.extremes, strict=True)]
        row = {}
        for metric in self.metrics:
            if metric in CLUTCH_METRICS:
                cells = [values[metric] for values in per_clutch]
            elif metric == "final_speeds":
                cells = list(speeds)
            else:
                cells = [stopped]
            row.update(zip(_columns_of(metric, self.driveline), cells, strict=True))
        return row


def _columns_of(metric: str, driveline: Driveline | None) -> list[str]:
    return metric_columns((metric,), driveline)


def _clutch_values(summary, extremes: ClutchExtremes) -> dict[str, object]:
    return {"lock_time": summary.lock_times_s[0] if summary.lock_times_s else None,
            "heat": summary.heat_j, "peak_temperature": summary.peak_temperature_k,
            "max_slip": extremes.max_slip_rad_s,
            "peak_torque_rate": extremes.peak_torque_rate_nm_s}

