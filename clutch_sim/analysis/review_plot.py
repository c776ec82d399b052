"""The review figure: four panels over time, engagement events marked, optionally a second
run overlaid (dashed) for comparison; a driveline's: every shaft speed, then two panels per
clutch. A clutch with an actuator model has one panel more, before its normal force: the
command and the chamber pressure (hydraulic, with the piston stroke) or the travel
(electromechanical), the kiss point as a line, the end of fill and the first torque marked."""

from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from clutch_sim.analysis.review import ActuatorTrace, actuator_traces
from clutch_sim.analysis.summary import DrivelineSummaryBuilder, RunSummary
from clutch_sim.bag import BagError
from clutch_sim.model.driveline import DrivelineSample
from clutch_sim.model.plant import Sample

STATE_FIELDS = (("locked", "C0"), ("engaged", "C1"), ("faulted", "C3"))
# An actuator panel's scales: bar and mm.
BAR_PER_PA = 1e-5
MM_PER_M = 1e3
# Its markers: (label, color, line style).
FILL_END_STYLE = ("end of fill", "tab:purple", "-")
FIRST_TORQUE_STYLE = ("first torque", "tab:brown", "--")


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


class _ActuatorAxes(NamedTuple):
    main: object  # the command and its response: pressure [bar] or travel [mm]
    stroke: object | None  # a hydraulic actuator's piston stroke [mm], right axis


def _actuator_axes(axis, trace: ActuatorTrace) -> _ActuatorAxes:
    return _ActuatorAxes(axis, axis.twinx() if trace.model == "hydraulic" else None)


def _draw_actuator(axes: _ActuatorAxes, trace: ActuatorTrace, label: str, style: str) -> None:
    """The command held (a step), the response and the kiss point of one clutch's actuator."""
    def series(name: str, scale: float) -> list[float]:
        return [value * scale for value in trace.signals[name]]

    name = f"{trace.clutch} " if trace.clutch else ""
    if axes.stroke is None:  # electromechanical: travel
        response, kiss, scale = "travel", "kiss point", MM_PER_M
        response_series, kiss_series = series("actuator_position", scale), series(
            "kiss_point", scale)
    else:
        response, kiss, scale = "chamber pressure", "kiss pressure", BAR_PER_PA
        response_series, kiss_series = series("actuator_pressure", scale), series(
            "kiss_pressure", scale)
        axes.stroke.plot(trace.time_s, series("actuator_position", MM_PER_M), style,
                         color="C2", linewidth=1, alpha=0.7,
                         label=f"{name}piston stroke{label}")
    axes.main.step(trace.time_s, [value * scale for value in trace.command], style,
                   where="post", color="C0",
                   label=f"{name}{trace.command_name.replace('_', ' ')}{label}")
    axes.main.plot(trace.time_s, response_series, style, color="C1",
                   label=f"{name}{response}{label}")
    axes.main.plot(trace.time_s, kiss_series, style if label else ":", color="k",
                   linewidth=1, label=f"{name}{kiss}{label}")


def _finish_actuator(axes: _ActuatorAxes, trace: ActuatorTrace) -> None:
    """The end of fill and the first torque marked, the axes labelled."""
    for times_s, (what, color, line_style) in ((trace.fill_ends_s, FILL_END_STYLE),
                                              (trace.first_torques_s, FIRST_TORQUE_STYLE)):
        for time_s in times_s:
            axes.main.axvline(time_s, color=color, linestyle=line_style, linewidth=1.2,
                              label=f"{what} ({time_s:.3f} s)")
    axes.main.set_ylabel("pressure [bar]" if axes.stroke is not None else "travel [mm]")
    handles, labels = axes.main.get_legend_handles_labels()
    if axes.stroke is not None:
        axes.stroke.set_ylabel("piston stroke [mm]")
        more_handles, more_labels = axes.stroke.get_legend_handles_labels()
        handles, labels = handles + more_handles, labels + more_labels
    axes.main.legend(handles, labels, loc="center right", fontsize="small")


def _same_clutch(trace: ActuatorTrace, others: list[ActuatorTrace]) -> ActuatorTrace | None:
    """The trace of the same clutch and actuator model among `others`, if any."""
    return next((other for other in others if (other.clutch, other.model)
                 == (trace.clutch, trace.model)), None)


def _draw_actuators(axes: list[_ActuatorAxes], traces: list[ActuatorTrace],
                    other: tuple[str, list[ActuatorTrace]] | None) -> None:
    """Each trace into its axes, the other run's of the same clutch overlaid (dashed)."""
    for trace_axes, trace in zip(axes, traces, strict=True):
        _draw_actuator(trace_axes, trace, "", "-")
        overlay = _same_clutch(trace, other[1]) if other else None
        if overlay is not None:
            _draw_actuator(trace_axes, overlay, f" ({other[0]})", "--")
        _finish_actuator(trace_axes, trace)


def review_figure(title: str, samples: list[Sample], summary: RunSummary,
                  other: tuple[str, list[Sample]] | None = None,
                  actuators: list[ActuatorTrace] = (),
                  other_actuators: list[ActuatorTrace] = ()) -> Figure:
    """The single clutch's figure; with an actuator model (`actuators`: its trace), its
    panel after the speeds."""
    actuators = list(actuators)
    figure, figure_axes = plt.subplots(4 + len(actuators), 1, sharex=True,
                                       figsize=(11, 11 + 2.75 * len(actuators)))
    figure_axes = list(figure_axes)
    actuator_axes = [_actuator_axes(figure_axes.pop(1), trace) for trace in actuators]
    panels = _panels(figure_axes)
    _draw_run(panels, samples, "", "-")
    if other is not None:
        _draw_run(panels, other[1], f" ({other[0]})", "--")
    _draw_actuators(actuator_axes, actuators,
                    (other[0], list(other_actuators)) if other is not None else None)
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
    return figure


def _save(figure: Figure, path: str | Path) -> Path:
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return Path(path)


def write_review_plot(path: str | Path, title: str, samples: list[Sample], summary: RunSummary,
                      other: tuple[str, list[Sample]] | None = None,
                      actuators: list[ActuatorTrace] = (),
                      other_actuators: list[ActuatorTrace] = ()) -> Path:
    """Write the figure to `path` (PNG, or any format matplotlib knows by its suffix)."""
    return _save(review_figure(title, samples, summary, other, actuators, other_actuators),
                 path)


def driveline_review_figure(title: str, samples: list[DrivelineSample],
                            summaries: DrivelineSummaryBuilder,
                            other: tuple[str, list[DrivelineSample]] | None = None,
                            actuators: list[ActuatorTrace] = (),
                            other_actuators: list[ActuatorTrace] = ()) -> Figure:
    """A driveline's figure: every shaft speed, then per clutch its actuator model (if it has
    one: `actuators`, the traces by clutch name), its normal force and torque, and its slip
    and temperature, with its engagement events."""
    by_clutch = {trace.clutch: trace for trace in actuators}
    clutch_actuators = [by_clutch.get(name) for name, _, _ in summaries.clutches]
    rows = 1 + 2 * len(clutch_actuators) + len(by_clutch)
    figure, axes = plt.subplots(rows, 1, sharex=True, figsize=(11, 2.6 * rows))
    # Each clutch's rows: (its actuator's axes or None, force row, slip row).
    clutch_axes, row = [], 1
    for trace in clutch_actuators:
        actuator_axes = None if trace is None else _actuator_axes(axes[row], trace)
        row += trace is not None
        clutch_axes.append((actuator_axes, axes[row], axes[row + 1]))
        row += 2
    runs = [(samples, "", "-")] + ([(other[1], f" ({other[0]})", "--")] if other else [])
    twins = [(force_axis.twinx(), slip_axis.twinx()) for _, force_axis, slip_axis in clutch_axes]
    for run_samples, label, style in runs:
        time_s = [s.time_s for s in run_samples]
        for i, name in enumerate(summaries.shaft_names):
            axes[0].plot(time_s, [s.shafts[i].speed_rad_s for s in run_samples], style,
                         color=f"C{i}", label=f"{name}{label}")
        for k, (name, _, _) in enumerate(summaries.clutches):
            def series(field: str, index: int = k, data=run_samples) -> list[float]:
                return [float(getattr(s.clutches[index], field)) for s in data]
            _, force_axis, slip_axis = clutch_axes[k]
            torque_axis, temperature_axis = twins[k]
            force_axis.plot(time_s, series("normal_force_n"), style, color="C3",
                            label=f"{name} normal force{label}")
            torque_axis.plot(time_s, series("clutch_torque_nm"), style, color="C4",
                             label=f"{name} clutch torque{label}")
            slip_axis.plot(time_s, series("slip_rad_s"), style, color="C2",
                           label=f"{name} slip{label}")
            temperature_axis.plot(time_s, series("temperature_k"), style, color="C5",
                                  label=f"{name} temperature{label}")
    drawn = [(trace_axes, trace) for (trace_axes, _, _), trace
             in zip(clutch_axes, clutch_actuators, strict=True) if trace is not None]
    _draw_actuators([trace_axes for trace_axes, _ in drawn], [trace for _, trace in drawn],
                    (other[0], list(other_actuators)) if other is not None else None)
    axes[0].set_ylabel("speed [rad/s]")
    axes[0].legend(loc="upper right", fontsize="small")
    for k, builder in enumerate(summaries.builders):
        _, force_axis, slip_axis = clutch_axes[k]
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
    return figure


def write_driveline_review_plot(path: str | Path, title: str, samples: list[DrivelineSample],
                                summaries: DrivelineSummaryBuilder,
                                other: tuple[str, list[DrivelineSample]] | None = None,
                                actuators: list[ActuatorTrace] = (),
                                other_actuators: list[ActuatorTrace] = ()) -> Path:
    """Write a driveline's figure to `path`."""
    return _save(driveline_review_figure(title, samples, summaries, other, actuators,
                                         other_actuators), path)


def run_figure(title: str, run, result, other=None) -> Figure:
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
    other_actuators = actuator_traces(other[1]) if other else []
    if driveline is None:
        overlay = (other[0], other[1].samples()) if other else None
        return review_figure(title, run.samples(), result.summary, overlay, result.actuators,
                             other_actuators)
    overlay = (other[0], other[1].driveline_samples()) if other else None
    return driveline_review_figure(title, run.driveline_samples(), result.driveline, overlay,
                                   result.actuators, other_actuators)


def write_run_plot(path: str | Path, title: str, run, result, other=None) -> Path:
    """Write run_figure to `path`."""
    return _save(run_figure(title, run, result, other), path)
