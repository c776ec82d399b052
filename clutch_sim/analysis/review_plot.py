"""The review figure: four panels over time, engagement events marked, optionally a second
run overlaid (dashed) for comparison; a driveline's: every shaft speed, then two panels per
clutch."""

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt

from clutch_sim.analysis.summary import DrivelineSummaryBuilder, RunSummary
from clutch_sim.bag import BagError
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.model.plant import Sample

STATE_FIELDS = (("locked", "C0"), ("engaged", "C1"), ("faulted", "C3"))


class _Panels(NamedTuple):
    speeds: object
    force: object
    torque: object  # right axis of the force panel
    temperature: object
    power: object  # right axis of the temperature panel
    states: object


def _panels(figure_axes) -> _Panels:
    speeds, force, temperature, states = figure_axes
    return _Panels(speeds, force, force.twinx(), temperature, temperature.twinx(), states)


def _draw_run(panels: _Panels, samples: list[Sample], label: str, style: str) -> None:
    def series(field: str, scale: float = 1.0) -> list[float]:
        return [float(getattr(s, field)) * scale for s in samples]

    time_s = series("time_s")
    panels.speeds.plot(time_s, series("base_speed_rad_s"), style, color="C0",
                       label=f"base speed{label}")
    panels.speeds.plot(time_s, series("follower_speed_rad_s"), style, color="C1",
                       label=f"follower speed{label}")
    panels.speeds.plot(time_s, series("slip_rad_s"), style, color="C2", label=f"slip{label}")
    panels.force.plot(time_s, series("normal_force_n"), style, color="C3",
                      label=f"normal force{label}")
    panels.torque.plot(time_s, series("clutch_torque_nm"), style, color="C4",
                       label=f"clutch torque{label}")
    panels.temperature.plot(time_s, series("temperature_k"), style, color="C5",
                            label=f"temperature{label}")
    panels.power.plot(time_s, series("power_w", 1e-3), style, color="C6",
                      label=f"dissipated power{label}")
    for offset, (field, color) in enumerate(STATE_FIELDS):
        panels.states.step(time_s, [1.1 * offset + v for v in series(field)], style,
                           where="post", color=color, label=f"{field}{label}")


def _mark_events(panels: _Panels, summary: RunSummary) -> None:
    _mark(summary, (panels.speeds, panels.force, panels.temperature, panels.states))


def _mark(summary: RunSummary, axes) -> None:
    """Engagement starts, locks and faults of one clutch as vertical lines."""
    for axis in axes:
        for engagement in summary.engagements:
            axis.axvline(engagement.start_s, color="0.4", linestyle=":", linewidth=1)
            if engagement.lock_s is not None:
                axis.axvline(engagement.lock_s, color="green", linestyle="--", linewidth=1)
        for fault_s in summary.fault_times_s:
            axis.axvline(fault_s, color="red", linestyle="-.", linewidth=1)


def write_review_plot(path: str | Path, title: str, samples: list[Sample], summary: RunSummary,
                      other: tuple[str, list[Sample]] | None = None) -> Path:
    """Write the figure to `path` (PNG, or any format matplotlib knows by its suffix)."""
    figure, figure_axes = plt.subplots(4, 1, sharex=True, figsize=(11, 11))
    panels = _panels(figure_axes)
    _draw_run(panels, samples, "", "-")
    if other is not None:
        _draw_run(panels, other[1], f" ({other[0]})", "--")
    _mark_events(panels, summary)
    panels.speeds.set_ylabel("speed [rad/s]")
    panels.force.set_ylabel("normal force [N]")
    panels.torque.set_ylabel("clutch torque [N m]")
    panels.temperature.set_ylabel("temperature [K]")
    panels.power.set_ylabel("dissipated power [kW]")
    panels.states.set_yticks([0.5, 1.6, 2.7], [field for field, _ in STATE_FIELDS])
    panels.states.set_xlabel("simulated time [s]")
    for axis, corner in ((panels.speeds, "upper right"), (panels.force, "upper left"),
                         (panels.torque, "upper right"), (panels.temperature, "upper left"),
                         (panels.power, "upper right"), (panels.states, "upper right")):
        axis.legend(loc=corner, fontsize="small")
    panels.speeds.set_title(f"{title}   (dotted: engagement start, dashed green: lock, "
                            "dash-dot red: fault)", fontsize="medium")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return Path(path)


def write_driveline_review_plot(path: str | Path, title: str, samples: list[DrivelineSample],
                                summaries: DrivelineSummaryBuilder,
                                other: tuple[str, list[DrivelineSample]] | None = None) -> Path:
    """A driveline's figure: every shaft speed, then per clutch its normal force and torque,
    and its slip and temperature, with its engagement events."""
    clutch_count = len(summaries.clutches)
    figure, axes = plt.subplots(1 + 2 * clutch_count, 1, sharex=True,
                                figsize=(11, 2.6 * (1 + 2 * clutch_count)))
    runs = [(samples, "", "-")] + ([(other[1], f" ({other[0]})", "--")] if other else [])
    twins = [(axes[1 + 2 * k].twinx(), axes[2 + 2 * k].twinx()) for k in range(clutch_count)]
    for run_samples, label, style in runs:
        time_s = [s.time_s for s in run_samples]
        for i, name in enumerate(summaries.shaft_names):
            axes[0].plot(time_s, [s.shafts[i].speed_rad_s for s in run_samples], style,
                         color=f"C{i}", label=f"{name}{label}")
        for k, (name, _, _) in enumerate(summaries.clutches):
            def series(field: str, index: int = k, data=run_samples) -> list[float]:
                return [float(getattr(s.clutches[index], field)) for s in data]
            force_axis, slip_axis = axes[1 + 2 * k], axes[2 + 2 * k]
            torque_axis, temperature_axis = twins[k]
            force_axis.plot(time_s, series("normal_force_n"), style, color="C3",
                            label=f"{name} normal force{label}")
            torque_axis.plot(time_s, series("clutch_torque_nm"), style, color="C4",
                             label=f"{name} clutch torque{label}")
            slip_axis.plot(time_s, series("slip_rad_s"), style, color="C2",
                           label=f"{name} slip{label}")
            temperature_axis.plot(time_s, series("temperature_k"), style, color="C5",
                                  label=f"{name} temperature{label}")
    axes[0].set_ylabel("speed [rad/s]")
    axes[0].legend(loc="upper right", fontsize="small")
    for k, builder in enumerate(summaries.builders):
        force_axis, slip_axis = axes[1 + 2 * k], axes[2 + 2 * k]
        _mark(builder.summary, (force_axis, slip_axis))
        force_axis.set_ylabel("normal force [N]")
        twins[k][0].set_ylabel("clutch torque [N m]")
        slip_axis.set_ylabel("slip [rad/s]")
        twins[k][1].set_ylabel("temperature [K]")
        for axis, corner in ((force_axis, "upper left"), (twins[k][0], "upper right"),
                             (slip_axis, "upper left"), (twins[k][1], "upper right")):
            axis.legend(loc=corner, fontsize="small")
    axes[-1].set_xlabel("simulated time [s]")
    axes[0].set_title(f"{title}   (dotted: engagement start, dashed green: lock, dash-dot "
                      "red: fault)", fontsize="medium")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return Path(path)


def write_run_plot(path: str | Path, title: str, run, result, other=None) -> Path:
    """The figure of a recorded run (`result` its Review) for either kind of plant, with
    `other` (name, RecordedRun) overlaid when it is the same plant."""
    driveline = run.params.driveline
    if other is not None:
        other_driveline = other[1].params.driveline
        if (driveline is None) != (other_driveline is None) or (driveline is not None and (
                [s.name for s in other_driveline.shafts] != [s.name for s in driveline.shafts]
                or [c.name for c in other_driveline.clutches]
                != [c.name for c in driveline.clutches])):
            raise BagError(f"--compare {other[0]}: not the same plant as {title} (shafts and "
                           "clutches differ), so it cannot be overlaid")
    if driveline is None:
        overlay = (other[0], other[1].samples()) if other else None
        return write_review_plot(path, title, run.samples(), result.summary, overlay)
    overlay = (other[0], other[1].driveline_samples()) if other else None
    return write_driveline_review_plot(path, title, run.driveline_samples(), result.driveline,
                                       overlay)
