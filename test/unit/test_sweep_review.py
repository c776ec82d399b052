"""`clutch-sim sweep-review`: the spread of each metric over a sweep's table, failed runs
counted but kept out of it, and the figure of every metric against every varied parameter
with the failed runs marked. The sweeps are tables written here in the layout of
clutch_sim.sweep.table (index, the varied names, the metrics, failure) beside a spec."""

import json
import random

import numpy as np
import pytest
import yaml
from matplotlib.collections import PathCollection

from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.sweep.review import load_sweep_table, review_sweep
from clutch_sim.sweep.review_plot import sweep_figure
from clutch_sim.sweep.runner import RunResult
from clutch_sim.sweep.table import ResultsTable
from msg_adapters.cli.main import main

MU = "friction.kinetic_coefficient"
TEMPERATURE = "thermal.initial_temperature"
STOP_REASON = "plant stopped: the temperature exceeds limits.max_temperature"


def write_sweep(sweep_dir, vary: list[str], metrics: list[str], rows: list[list],
                spec_order: list[str] | None = None):
    """A sweep directory: spec.yaml with `vary` in `spec_order` (default: the table's),
    results.csv written by the sweep's own table of `rows` (index, varied values, metrics,
    failure; None: a metric that does not apply)."""
    sweep_dir.mkdir()
    spec = {"scenario": "engagement.yaml", "runs": len(rows), "seed": 7,
            "vary": {name: {"uniform": [0.0, 1.0]} for name in spec_order or vary},
            "metrics": metrics, "keep": "none"}
    (sweep_dir / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    table = ResultsTable(sweep_dir / "results.csv", ["index", *vary, *metrics, "failure"], {})
    for index, *cells, failure in rows:
        table.add(RunResult(index, dict(zip(vary, cells[:len(vary)], strict=True)),
                            dict(zip(metrics, cells[len(vary):], strict=True)), failure))
    table.finish()
    return sweep_dir


def append_line(sweep_dir, line: str) -> None:
    with (sweep_dir / "results.csv").open("a") as file:
        file.write(line + "\n")


@pytest.fixture
def hundred_and_one(tmp_path):
    """Runs 0..100 whose lock_time is its index, shuffled, and three failed runs with
    absurd values of their own: the spread of the others is known in closed form."""
    rows = [[i, 0.25 + i * 1e-3, 300.0, float(i), None, False, ""] for i in range(101)]
    rows += [[101 + k, 0.3, 353.15, 1e6, 5.0, True, STOP_REASON] for k in range(3)]
    random.Random(3).shuffle(rows)
    return write_sweep(tmp_path / "sweep", [MU, TEMPERATURE],
                       ["lock_time", "heat", "stopped"], rows)


def test_each_metric_spreads_over_the_runs_that_did_not_fail(hundred_and_one):
    spreads = {spread.name: spread for spread in review_sweep(hundred_and_one).spreads}
    lock = spreads["lock_time"]
    # 0..100: numpy's linear percentiles fall on the values themselves.
    assert (lock.n, lock.failed) == (101, 3)
    assert (lock.min, lock.p5, lock.median, lock.p95, lock.max) == (0.0, 5.0, 50.0, 95.0, 100.0)
    # heat is empty but for the failed runs: nothing to spread.
    assert (spreads["heat"].n, spreads["heat"].failed, spreads["heat"].median) == (0, 3, None)
    # The booleans read as 0 and 1; only the failed runs stopped.
    assert (spreads["stopped"].n, spreads["stopped"].max) == (101, 0.0)


def test_the_text_and_the_json_summaries_give_the_spreads_and_the_failures(
        hundred_and_one, capsys):
    assert main(["sweep-review", str(hundred_and_one), "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert (document["runs"], document["failed"]) == (104, 3)
    assert document["failures"] == {STOP_REASON: 3}
    assert document["varied"] == [MU, TEMPERATURE]
    assert document["metrics"]["lock_time"] == {
        "n": 101, "failed": 3, "min": 0.0, "p5": 5.0, "median": 50.0, "p95": 95.0, "max": 100.0}
    assert document["metrics"]["heat"]["min"] is None

    assert main(["sweep-review", str(hundred_and_one)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"sweep {hundred_and_one}: 104 runs, 3 failed"
    assert lines[1] == f"  failed 3 x: {STOP_REASON}"
    assert lines[2].split() == ["metric", "n", "failed", "min", "p5", "median", "p95", "max"]
    assert lines[3].split() == ["lock_time", "101", "3", "0", "5", "50", "95", "100"]
    assert lines[4].split() == ["heat", "0", "3", "-", "-", "-", "-", "-"]


def test_the_varied_columns_follow_the_table_and_a_choice_of_names_stays_names(tmp_path):
    rows = [[0, "smooth", 0.3, 0.2, ""], [1, "fixed", 0.25, 0.3, ""]]
    sweep = write_sweep(tmp_path / "sweep", ["friction.model", MU], ["lock_time"], rows,
                        spec_order=[MU, "friction.model"])  # as a sorted dump would write it
    table = load_sweep_table(sweep)
    assert table.varied == {"friction.model": ["smooth", "fixed"], MU: [0.3, 0.25]}
    assert table.metrics == {"lock_time": [0.2, 0.3]}
    assert table.indices == [0, 1]


@pytest.mark.parametrize("damage, culprit", [
    ("no directory", "no such directory"),
    ("no spec", "no spec.yaml in it"),
    ("no table", "no results.csv in it"),
    ("other varied names", "are not 'index', the varied names of spec.yaml"),
    ("not a number", "run 1, lock_time: 'fast' is not a number"),
    ("not finite", "run 1, lock_time: 'nan' is not finite"),
    ("short row", "a row is not 4 cells"),
])
def test_a_directory_that_is_not_a_finished_sweep_is_one_line_naming_the_culprit(
        tmp_path, capsys, damage, culprit):
    sweep = tmp_path / "sweep"
    if damage != "no directory":
        write_sweep(sweep, [MU], ["lock_time"], [[0, 0.25, 0.1, ""]])
        lines = {"not a number": "1,0.3,fast,", "not finite": "1,0.3,nan,",
                 "short row": "1,0.3,"}
        if damage in lines:
            append_line(sweep, lines[damage])
        if damage == "no spec":
            (sweep / "spec.yaml").unlink()
        if damage == "no table":
            (sweep / "results.csv").unlink()
        if damage == "other varied names":
            (sweep / "spec.yaml").write_text(yaml.safe_dump({"vary": {TEMPERATURE: {}}}))
    with pytest.raises(ConfigFileError, match=culprit):
        load_sweep_table(sweep)
    assert main(["sweep-review", str(sweep), "--plot", str(tmp_path / "a.png")]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith("clutch-sim sweep-review: error: ") and culprit in line
    assert not (tmp_path / "a.png").exists()


def test_an_unknown_image_format_is_refused_before_the_table_is_read(tmp_path, capsys):
    assert main(["sweep-review", str(tmp_path / "absent"), "--plot", "out.xyz"]) == 2
    assert "unknown image extension .xyz" in capsys.readouterr().err


def scatters(axis) -> list[PathCollection]:
    return [c for c in axis.collections if isinstance(c, PathCollection)]


def in_axes_coordinates(axis, collection) -> np.ndarray:
    """The collection's points as fractions of the panel (0 bottom, 1 top)."""
    display = collection.get_offset_transform().transform(collection.get_offsets())
    return axis.transAxes.inverted().transform(display)


def test_the_figure_has_a_panel_per_metric_and_parameter_and_marks_every_failed_run(tmp_path):
    rows = [[0, 0.25, 300.0, 0.40, None, ""], [1, 0.30, 353.15, 0.30, None, ""],
            [2, 0.35, 253.15, 0.20, None, ""], [3, 0.33, 300.0, None, None, STOP_REASON]]
    table = load_sweep_table(write_sweep(tmp_path / "sweep", [MU, TEMPERATURE],
                                         ["lock_time", "heat"], rows))
    figure = sweep_figure(table, "sweep")
    panels = [axis for axis in figure.axes if axis.get_label() != "<colorbar>"]
    assert len(panels) == 4  # 2 metrics x 2 varied parameters
    grid = {(axis.get_subplotspec().rowspan.start, axis.get_subplotspec().colspan.start): axis
            for axis in panels}
    assert grid[(0, 0)].get_ylabel() == "lock_time" and grid[(1, 0)].get_ylabel() == "heat"
    assert grid[(1, 0)].get_xlabel() == MU and grid[(1, 1)].get_xlabel() == TEMPERATURE
    figure.canvas.draw()  # the limits and transforms as drawn
    done, failed = scatters(grid[(0, 0)])
    assert done.get_offsets().tolist() == [[0.25, 0.40], [0.30, 0.30], [0.35, 0.20]]
    # The failed run: at its own parameter value, on the panel's bottom edge.
    [[x_data, _]] = failed.get_offsets().tolist()
    assert x_data == 0.33
    [[_, y_fraction]] = in_axes_coordinates(grid[(0, 0)], failed)
    assert y_fraction == pytest.approx(0.0, abs=1e-9)
    # Below every run that did not fail.
    assert in_axes_coordinates(grid[(0, 0)], done)[:, 1].min() > 0.05
    # heat has no value at all: the failed run is still marked, the panel says so.
    [failed_heat] = scatters(grid[(1, 1)])
    assert failed_heat.get_offsets().tolist() == [[300.0, 0.0]]
    assert [text.get_text() for text in grid[(1, 1)].texts] == ["no values"]
    legend = [text.get_text() for text in figure.legends[0].get_texts()]
    assert legend == ["run (3)", "failed run, on the bottom edge (1)"]


def test_the_plot_is_written_in_the_format_its_name_gives(hundred_and_one, tmp_path, capsys):
    path = tmp_path / "sweep.png"
    assert main(["sweep-review", str(hundred_and_one), "--plot", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capsys.readouterr().out.splitlines()[-1] == f"plot  {path}"
