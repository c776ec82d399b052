"""The review figure of a recorded run, drawn from its decimated signals (figure_data), so a
one-hour run draws as fast as a short one and still shows every spike and every lock.

One row per panel, sharing the time axis: the speeds; a clutch with an actuator model its
actuator (the command and the chamber pressure with the piston stroke, or the travel; the
kiss point as a line); the normal force and the clutch torque; the temperature and the
dissipated power (a driveline clutch: its slip and temperature); then each state as a lane
of its own. A driveline has its shaft speeds first, its springs' torques and twists (if it
has springs), then these rows per clutch. Engagement
starts, locks, unlocks, faults, fault clearings, ends of fill, first torques and recorded
requests of runs[0] are marked as vertical lines (whole kinds, at most MAX_MARKER_LINES in
all) and every one as a tick on the events lane at the bottom. Legends sit in a column of
their own beside the panels. A second run (compare) is overlaid, thinner and lighter, and
each run is labelled by its bag's name.
"""

from collections import defaultdict
from pathlib import Path
from typing import NamedTuple

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from clutch_sim.analysis.figure_data import ActuatorMarks, FigureRun
from clutch_sim.bag import BagError

# Okabe and Ito's palette, told apart with the common colour-vision deficiencies.
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky blue": "#56B4E9",
             "bluish green": "#009E73", "yellow": "#F0E442", "blue": "#0072B2",
             "vermillion": "#D55E00", "reddish purple": "#CC79A7"}
# The k-th curve of a panel (its left axis first, then its right): a colour and a line
# style of its own, so the curves stay apart in greyscale too. No yellow: too pale on white.
CURVE_COLOURS = tuple(OKABE_ITO[name] for name in (
    "blue", "orange", "bluish green", "vermillion", "reddish purple", "sky blue", "black"))
CURVE_STYLES = ("-", "--", "-.", ":")
# runs[0] and the compared run: the same colours and styles, the compared one thinner and
# lighter.
RUN_STYLES = ({"linewidth": 1.4}, {"linewidth": 0.9, "alpha": 0.6})
STATES = {"locked": OKABE_ITO["bluish green"], "engaged": OKABE_ITO["blue"],
          "faulted": OKABE_ITO["vermillion"]}
# The marker kinds: (colour, line style), in the order they are chosen for the few lines.
MARKER_STYLES = {
    "fault": (OKABE_ITO["vermillion"], "-"),
    "fault cleared": (OKABE_ITO["vermillion"], ":"),
    "request": (OKABE_ITO["black"], "-."),
    "lock": (OKABE_ITO["bluish green"], "--"),
    "unlock": (OKABE_ITO["reddish purple"], "--"),
    "end of fill": (OKABE_ITO["blue"], "-."),
    "first torque": (OKABE_ITO["orange"], "-."),
    "engagement start": (OKABE_ITO["sky blue"], ":"),
}
MAX_MARKER_LINES = 30  # more would hide the curves; every marker is on the events lane
BAR_PER_PA = 1e-5
MM_PER_M = 1e3
KW_PER_W = 1e-3
# Layout, inches: the figure's width, a panel's and a lane's height, an events lane row's.
WIDTH_IN = 12.0
PANEL_HEIGHT_IN = 2.4
LANE_HEIGHT_IN = 0.45
EVENT_ROW_HEIGHT_IN = 0.25
DPI = 90


class Curve(NamedTuple):
    signal: str  # the clutch's signal without its prefix (a shaft's: its full name)
    label: str
    scale: float = 1.0
    step: bool = False  # a held value (a command), drawn as steps


class Panel(NamedTuple):
    clutch: str | None  # whose signals and markers: '' or a clutch; None: shafts, requests only
    ylabel: str
    left: tuple[Curve, ...]
    right_ylabel: str = ""
    right: tuple[Curve, ...] = ()
    actuator: ActuatorMarks | None = None  # an actuator panel: drawn of runs with that model


class Lane(NamedTuple):
    clutch: str
    state: str  # a key of STATES


class Marker(NamedTuple):
    time_s: float
    kind: str  # a key of MARKER_STYLES
    clutch: str | None  # None: a request, marked on every panel
    row: str  # its row on the events lane


def _prefix(clutch: str | None) -> str:
    return f"{clutch}/" if clutch else ""


def _named(clutch: str | None, what: str) -> str:
    return f"{clutch} {what}" if clutch else what


def _actuator_panel(marks: ActuatorMarks) -> Panel:
    command = marks.command_name.replace("_", " ")
    if marks.model == "hydraulic":
        return Panel(marks.clutch, "pressure [bar]", (
            Curve("command", command, BAR_PER_PA, step=True),
            Curve("actuator_pressure", "chamber pressure", BAR_PER_PA),
            Curve("kiss_pressure", "kiss pressure", BAR_PER_PA)),
            "piston stroke [mm]", (Curve("actuator_position", "piston stroke", MM_PER_M),),
            actuator=marks)
    return Panel(marks.clutch, "travel [mm]", (
        Curve("command", command, MM_PER_M, step=True),
        Curve("actuator_position", "travel", MM_PER_M),
        Curve("kiss_point", "kiss point", MM_PER_M)), actuator=marks)


def _clutch_rows(run: FigureRun, clutch: str, second_panel: Panel) -> list:
    """A clutch's actuator panel (if it has an actuator model), its normal force and torque,
    `second_panel`, and its state lanes."""
    actuators = [_actuator_panel(marks) for marks in run.actuators if marks.clutch == clutch]
    force = Panel(clutch, "normal force [N]", (Curve("applied_normal_force", "normal force"),),
                  "clutch torque [N m]", (Curve("clutch_torque", "clutch torque"),))
    return [*actuators, force, second_panel, *(Lane(clutch, state) for state in STATES)]


def _rows(run: FigureRun) -> list:
    driveline = run.params.driveline
    if driveline is None:
        speeds = Panel("", "speed [rad/s]", (Curve("base_speed", "base speed"),
                                             Curve("follower_speed", "follower speed"),
                                             Curve("slip", "slip")))
        heat = Panel("", "temperature [°C]", (Curve("temperature_c", "temperature"),),
                     "dissipated power [kW]", (Curve("power", "dissipated power", KW_PER_W),))
        return [speeds, *_clutch_rows(run, "", heat)]
    rows = [Panel(None, "speed [rad/s]",
                  tuple(Curve(f"{shaft.name}.speed", shaft.name) for shaft in driveline.shafts))]
    if driveline.springs:
        rows.append(Panel(None, "spring torque [N m]",
                          tuple(Curve(f"{s.name}/torque", f"{s.name} torque")
                                for s in driveline.springs),
                          "spring twist [rad]",
                          tuple(Curve(f"{s.name}/twist", f"{s.name} twist")
                                for s in driveline.springs)))
    for clutch in driveline.clutches:
        slip = Panel(clutch.name, "slip [rad/s]", (Curve("slip", "slip"),),
                     "temperature [°C]", (Curve("temperature_c", "temperature"),))
        rows += _clutch_rows(run, clutch.name, slip)
    return rows


def _markers(run: FigureRun) -> list[Marker]:
    """Every instant to mark, clutch by clutch, then the recorded requests."""
    markers = []

    def add(clutch: str, kind: str, times_s) -> None:
        markers.extend(Marker(t, kind, clutch, _named(clutch, kind)) for t in times_s)

    for clutch, summary in run.summaries.items():
        add(clutch, "engagement start", [e.start_s for e in summary.engagements])
        add(clutch, "lock", summary.lock_times_s)
        add(clutch, "unlock", summary.unlock_times_s)
        add(clutch, "fault", summary.fault_times_s)
        add(clutch, "fault cleared", summary.fault_cleared_times_s)
    for marks in run.actuators:
        add(marks.clutch, "end of fill", marks.fill_ends_s)
        add(marks.clutch, "first torque", marks.first_torques_s)
    markers += [Marker(t, "request", None, action) for t, action in run.events_s]
    return markers


def _marker_lines(markers: list[Marker]) -> list[Marker]:
    """The markers drawn as lines: kind by kind in MARKER_STYLES' order (faults and requests
    before locks), a kind only if all of it fits within MAX_MARKER_LINES."""
    by_kind = defaultdict(list)
    for marker in markers:
        by_kind[marker.kind].append(marker)
    lines = []
    for kind in MARKER_STYLES:
        if len(lines) + len(by_kind[kind]) <= MAX_MARKER_LINES:
            lines += by_kind[kind]
    return lines


def _same_plant(run: FigureRun, other: FigureRun) -> bool:
    mine, theirs = run.params.driveline, other.params.driveline
    if mine is None or theirs is None:
        return mine is None and theirs is None
    return all([e.name for e in getattr(mine, kind)] == [e.name for e in getattr(theirs, kind)]
               for kind in ("shafts", "clutches", "springs"))


def _has_actuator(run: FigureRun, marks: ActuatorMarks) -> bool:
    return any((a.clutch, a.model) == (marks.clutch, marks.model) for a in run.actuators)


def _draw_panel(axis, panel: Panel, runs: list[FigureRun]) -> list:
    """The panel's curves of every run that has them; the lines drawn, for the legend."""
    right = axis.twinx() if panel.right else None
    sides = [(curve, axis) for curve in panel.left] + [(curve, right) for curve in panel.right]
    handles = []
    for index, run in enumerate(runs):
        if panel.actuator is not None and not _has_actuator(run, panel.actuator):
            continue
        for k, (curve, side) in enumerate(sides):
            name = _prefix(panel.clutch) + curve.signal
            if name not in run.series.names:
                continue
            time_s, value = run.series.series(name)
            label = _named(panel.clutch, curve.label)
            [line] = side.plot(time_s, value * curve.scale,
                               color=CURVE_COLOURS[k % len(CURVE_COLOURS)],
                               linestyle=CURVE_STYLES[k % len(CURVE_STYLES)],
                               drawstyle="steps-post" if curve.step else "default",
                               label=label + (f" ({run.label})" if len(runs) > 1 else ""),
                               **RUN_STYLES[index])
            handles.append(line)
    axis.set_ylabel(panel.ylabel)
    if right is not None:
        right.set_ylabel(panel.right_ylabel)
    return handles


def _draw_marker_lines(axis, panel: Panel, lines: list[Marker]) -> None:
    """The marker lines of the panel's clutch, and the requests."""
    for marker in lines:
        if marker.clutch is None or marker.clutch == panel.clutch:
            colour, style = MARKER_STYLES[marker.kind]
            axis.axvline(marker.time_s, color=colour, linestyle=style, linewidth=1.0,
                         label=marker.kind)


def _draw_lane(axis, lane: Lane, runs: list[FigureRun]) -> list:
    """One state as steps between its false and true ticks, filled where true (runs[0])."""
    colour, handles = STATES[lane.state], []
    for index, run in enumerate(runs):
        name = _prefix(lane.clutch) + lane.state
        if name not in run.series.names:
            continue
        time_s, value = run.series.series(name)
        [line] = axis.plot(time_s, value, drawstyle="steps-post", color=colour,
                           label=run.label, **RUN_STYLES[index])
        handles.append(line)
        if index == 0:
            axis.fill_between(time_s, value, step="post", color=colour, alpha=0.25,
                              linewidth=0)
    axis.set_yticks([0.0, 1.0], ["false", "true"])
    axis.set_ylim(-0.25, 1.25)
    axis.set_ylabel(_named(lane.clutch, lane.state), rotation=0, ha="right", va="center")
    return handles


def _draw_events(axis, markers: list[Marker], label: str) -> list:
    """Every marker (of the run `label`, '' alone) as a tick on its row; the legend handles
    of the kinds present."""
    by_row = defaultdict(list)
    for marker in markers:
        by_row[marker.row].append(marker)
    for row, of_row in enumerate(by_row.values()):
        colour, _ = MARKER_STYLES[of_row[0].kind]
        axis.vlines([m.time_s for m in of_row], row - 0.35, row + 0.35, colors=colour,
                    linewidth=1.0)
    axis.set_yticks(range(len(by_row)), list(by_row))
    axis.set_ylim(len(by_row) - 0.5, -0.5)  # the first row on top
    axis.set_ylabel(f"events ({label})" if label else "events")
    kinds = dict.fromkeys(marker.kind for marker in markers)
    return [Line2D([], [], color=MARKER_STYLES[kind][0], linestyle=MARKER_STYLES[kind][1],
                   label=kind) for kind in MARKER_STYLES if kind in kinds]


def _title(title: str, markers: list[Marker], lines: list[Marker]) -> str:
    if len(lines) == len(markers):
        return title
    drawn = {marker.kind for marker in lines}
    ticked = [kind for kind in MARKER_STYLES
              if kind not in drawn and any(m.kind == kind for m in markers)]
    return (f"{title}\n{len(lines)} of {len(markers)} markers drawn as lines; "
            f"{', '.join(ticked)}: ticks on the events lane only")


def _heights_in(rows: list, event_rows: int) -> list[float]:
    heights = [PANEL_HEIGHT_IN if isinstance(row, Panel) else LANE_HEIGHT_IN for row in rows]
    if event_rows:
        heights.append(max(1.6, EVENT_ROW_HEIGHT_IN * event_rows))  # room for its legend
    return heights


def _check_comparable(runs: list[FigureRun]) -> None:
    for other in runs[1:]:
        if not _same_plant(runs[0], other):
            raise BagError(f"--compare {other.label}: not the same plant as {runs[0].label} "
                           "(its shafts, clutches or springs differ), so it cannot be overlaid")


def _draw_rows(data_axes: list, rows: list, runs: list[FigureRun],
               lines: list[Marker]) -> list[tuple[int, list]]:
    """Every panel and lane into its axes; (row, legend handles) of those with a legend."""
    legends = []
    for i, (axis, row) in enumerate(zip(data_axes, rows, strict=True)):
        if isinstance(row, Panel):
            legends.append((i, _draw_panel(axis, row, runs)))
            _draw_marker_lines(axis, row, lines)
        else:
            handles = _draw_lane(axis, row, runs)
            if len(runs) > 1 and row.state == next(iter(STATES)):  # a clutch's first lane
                legends.append((i, handles))
    return legends


def run_figure(runs: list[FigureRun], title: str) -> Figure:
    """The figure of runs[0], runs[1] (if given) overlaid; raises BagError if runs[1] is
    not the same plant (other shafts or clutches)."""
    _check_comparable(runs)
    run = runs[0]
    rows, markers = _rows(run), _markers(run)
    lines = _marker_lines(markers)
    event_rows = len({marker.row for marker in markers})
    heights = _heights_in(rows, event_rows)
    figure = Figure(figsize=(WIDTH_IN, sum(heights) + 0.8), layout="constrained")
    # The panels in the wide column, each one's legend beside it, off the data.
    grid = figure.add_gridspec(len(heights), 2, width_ratios=(4.5, 1.0),
                               height_ratios=heights)
    first = figure.add_subplot(grid[0, 0])
    data_axes = [first] + [figure.add_subplot(grid[i, 0], sharex=first)
                           for i in range(1, len(heights))]
    legends = _draw_rows(data_axes[:len(rows)], rows, runs, lines)
    if event_rows:
        compared = run.label if len(runs) > 1 else ""
        legends.append((len(rows), _draw_events(data_axes[-1], markers, compared)))
    for i, handles in legends:
        if handles:
            legend_axis = figure.add_subplot(grid[i, 1])
            legend_axis.axis("off")
            legend_axis.legend(handles=handles, loc="upper left", borderaxespad=0.0,
                               fontsize="small")
    for axis in data_axes[:-1]:
        axis.tick_params(labelbottom=False)
    start_s, end_s = min(r.series.start_s for r in runs), max(r.series.end_s for r in runs)
    if end_s > start_s:  # (a one-sample run keeps matplotlib's margins)
        first.set_xlim(start_s, end_s)
    data_axes[-1].set_xlabel("simulated time [s]")
    figure.suptitle(_title(title, markers, lines))
    return figure


def image_formats() -> list[str]:
    """The image file extensions the figure can be written as (without the dot)."""
    return sorted(FigureCanvasAgg.get_supported_filetypes())


def check_image_path(path: str | Path) -> None:
    """Raise ValueError (one line) if `path`'s extension is not an image format we write."""
    formats = image_formats()
    suffix = Path(path).suffix
    if suffix.lower().lstrip(".") not in formats:
        raise ValueError(f"{path}: unknown image extension {suffix or '(none)'} (supported: "
                         f"{', '.join('.' + name for name in formats)})")


def write_run_plot(path: str | Path, runs: list[FigureRun], title: str) -> Path:
    """Write run_figure to `path`, in the format its extension names (check_image_path)."""
    check_image_path(path)
    run_figure(runs, title).savefig(path, dpi=DPI)
    return Path(path)
