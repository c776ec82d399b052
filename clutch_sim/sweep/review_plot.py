"""The figure of a sweep: a grid of small scatter panels, a row per metric and a column per
varied parameter (the run index if nothing varies), each run a point at its value of the
parameter and of the metric. A failed run is never dropped: it is a cross on the panel's
bottom edge at its value of the parameter, so where in the parameter space runs fail shows
in every column. The palette and the image formats are the run review's (review_plot)."""

from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from clutch_sim.analysis.review_plot import DPI, OKABE_ITO, check_image_path
from clutch_sim.sweep.review import SweepTable

RUN_STYLE = {"color": OKABE_ITO["blue"], "marker": "o", "s": 9.0, "alpha": 0.6,
             "linewidths": 0.0}
FAILED_STYLE = {"color": OKABE_ITO["vermillion"], "marker": "x", "s": 30.0,
                "linewidths": 1.2, "clip_on": False}
# The room between a panel's lowest value and its bottom edge, where the failed runs are
# (a fraction of the values' range; matplotlib's default is 0.05).
Y_MARGIN = 0.12
# Layout, inches: one panel's width and height, and the room for the legend below.
PANEL_WIDTH_IN = 2.6
PANEL_HEIGHT_IN = 1.8
LEGEND_HEIGHT_IN = 0.6


def _x_columns(table: SweepTable) -> dict[str, list]:
    return table.varied or {"index": list(table.indices)}


def _draw_panel(axis, x: list, y: list, failed: list[bool]) -> None:
    """The runs that did not fail as points; the failed ones as crosses on the bottom edge
    (x in data, y in axes coordinates, so the metric's range does not move them)."""
    done = [(xi, yi) for xi, yi, bad in zip(x, y, failed, strict=True)
            if yi is not None and not bad]
    if done:
        axis.scatter(*zip(*done, strict=True), **RUN_STYLE)
    else:
        axis.text(0.5, 0.5, "no values", transform=axis.transAxes, ha="center", va="center",
                  color=OKABE_ITO["black"], fontsize="small")
    failed_x = [xi for xi, bad in zip(x, failed, strict=True) if bad]
    if failed_x:
        axis.margins(y=Y_MARGIN)
        axis.scatter(failed_x, [0.0] * len(failed_x), transform=axis.get_xaxis_transform(),
                     **FAILED_STYLE)


def _legend_handles(table: SweepTable) -> list[Line2D]:
    done = len(table.failures) - sum(table.failed)
    return [Line2D([], [], linestyle="", marker="o", color=RUN_STYLE["color"],
                   label=f"run ({done})"),
            Line2D([], [], linestyle="", marker="x", color=FAILED_STYLE["color"],
                   label=f"failed run, on the bottom edge ({sum(table.failed)})")]


def sweep_figure(table: SweepTable, title: str) -> Figure:
    """Every metric of `table` against every varied parameter."""
    x_columns = _x_columns(table)
    metrics = table.metrics or {"(no metrics)": [None] * len(table.indices)}
    rows, columns = len(metrics), len(x_columns)
    figure = Figure(figsize=(PANEL_WIDTH_IN * columns + 0.6,
                             PANEL_HEIGHT_IN * rows + LEGEND_HEIGHT_IN + 0.4),
                    layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False, sharex="col", sharey="row")
    for row, (metric, y) in enumerate(metrics.items()):
        for column, (name, x) in enumerate(x_columns.items()):
            axis = axes[row][column]
            _draw_panel(axis, x, y, table.failed)
            if column == 0:
                axis.set_ylabel(metric, fontsize="small")
            if row == rows - 1:
                axis.set_xlabel(name, fontsize="small")
            axis.tick_params(labelsize="x-small")
    figure.legend(handles=_legend_handles(table), loc="outside lower center", ncols=2,
                  fontsize="small")
    figure.suptitle(title)
    return figure


def write_sweep_plot(path: str | Path, table: SweepTable, title: str) -> Path:
    """Write sweep_figure to `path`, in the format its extension names (check_image_path)."""
    check_image_path(path)
    sweep_figure(table, title).savefig(path, dpi=DPI)
    return Path(path)
