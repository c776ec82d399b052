"""The review figure's actuator panels, checked on the matplotlib objects the figure is built
of: for a clutch with an actuator model, a panel with its command, its response and the kiss
point as a line, and the end of fill and the first torque at the times the run's CSV gives
(read here on its own); no panel for an ideal clutch, so an ideal run's figure is as before."""

import csv

import matplotlib.pyplot as plt
import pytest

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.review import review
from clutch_sim.analysis.review_plot import run_figure, write_run_plot
from msg_adapters.cli.main import main as clutch_sim
from support import CONFIG

HYDRAULIC = ("actuators/hydraulic_wet_clutch.yaml",
             "actuators/scenarios/hydraulic_fill_and_ramp.yaml")
ELECTROMECHANICAL = ("actuators/electromechanical_dry_clutch.yaml",
                     "actuators/scenarios/electromechanical_travel_ramp.yaml")
IDEAL = ("cone_clutch.yaml", "scenarios/engagement.yaml")
# The DCT with c1 hydraulic and c2 ideal (its own actuator section overrides the top
# level's): a launch on c1 alone, 0.4 s.
C2 = "c2: {base: engine, follower: even, thermal: {mass: 60.0}"
MIXED_LAUNCH = """duration: 0.4
inputs:
  c1/pressure_command: [[0.0, 0.0], [0.001, 8.0e+5], [0.05, 8.0e+5], [0.051, 2.0e+5],
                        [0.08, 2.0e+5], [0.2, 2.6e+6]]
  engine/torque: {step: {height: 120.0, start_time: 0.05}}
"""
IDEAL_PANEL_LABELS = ["speed [rad/s]", "normal force [N]", "temperature [K]", ""]


def record(folder, name: str, params, scenario) -> tuple[list[dict[str, str]], object, object]:
    """`clutch-sim simulate --csv --record` in this process: the CSV rows, the figure of the
    recorded run and the run."""
    out, bag = folder / f"{name}.csv", folder / name
    assert clutch_sim(["simulate", "--params", str(params), "--scenario", str(scenario),
                       "--csv", str(out), "--record", str(bag)]) == 0
    with out.open(newline="") as file:
        rows = list(csv.DictReader(file))
    run = load_run(bag)
    return rows, run_figure(name, run, review(run)), run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    dct = (CONFIG / "drivelines/dct_hydraulic.yaml").read_text()
    assert C2 in dct
    (folder / "mixed.yaml").write_text(dct.replace(C2, C2 + ", actuator: {model: ideal}"))
    (folder / "launch.yaml").write_text(MIXED_LAUNCH)
    made = {name: record(folder, name, CONFIG / params, CONFIG / scenario) for name, (
        params, scenario) in {"hydraulic": HYDRAULIC, "electromechanical": ELECTROMECHANICAL,
                              "ideal": IDEAL}.items()}
    made["mixed"] = record(folder, "mixed", folder / "mixed.yaml", folder / "launch.yaml")
    yield made
    for _, figure, _ in made.values():
        plt.close(figure)


def first_time(rows, condition) -> float:
    return next(float(row["time"]) for row in rows if condition(row))


def panel(figure, ylabel: str):
    """The panel whose left axis has `ylabel` (exactly one)."""
    [axis] = [axis for axis in figure.axes if axis.get_ylabel() == ylabel]
    return axis


def lines(axis, label: str) -> list:
    return [line for line in axis.get_lines() if line.get_label().startswith(label)]


def marker_times(axis, what: str) -> list[float]:
    """The times of the vertical marker lines labelled `what (<time> s)`."""
    times = []
    for line in lines(axis, f"{what} ("):
        start, end = line.get_xdata()
        assert start == end  # vertical
        times.append(float(start))
    return times


def expected_markers(rows, prefix: str = "") -> tuple[float, float]:
    """From the CSV: the first row in contact (the actuator at its kiss point) and the
    first engaged row."""
    return (first_time(rows, lambda r: float(r[f"{prefix}actuator_position"])
                       >= float(r[f"{prefix}kiss_point"])),
            first_time(rows, lambda r: r[f"{prefix}engaged"] == "1"))


def test_a_hydraulic_run_has_its_panel_after_the_speeds_with_kiss_pressure_and_markers(runs):
    rows, figure, _ = runs["hydraulic"]
    axis = panel(figure, "pressure [bar]")
    assert figure.axes[1] is axis  # right after the speeds, before the normal force
    fill_end_s, first_torque_s = expected_markers(rows)
    assert 0.12 < fill_end_s <= first_torque_s < 0.2  # the scenario's fill, not t = 0
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]
    [kiss] = lines(axis, "kiss pressure")
    assert list(kiss.get_ydata()) == pytest.approx([1.3] * len(rows), rel=1e-12)  # bar
    [command] = lines(axis, "pressure command")
    assert max(command.get_ydata()) == pytest.approx(16.0)  # the ramp's end
    assert command.get_ydata()[60] == pytest.approx(8.0)  # the fill pulse, at 0.06 s
    [chamber] = lines(axis, "chamber pressure")
    assert list(chamber.get_ydata()) == pytest.approx(
        [float(r["actuator_pressure"]) * 1e-5 for r in rows], rel=1e-12)
    # The piston stroke on the panel's right axis, in mm.
    [stroke_axis] = [a for a in figure.axes if a.get_ylabel() == "piston stroke [mm]"]
    [stroke] = lines(stroke_axis, "piston stroke")
    assert max(stroke.get_ydata()) == pytest.approx(1.5)


def test_an_electromechanical_run_has_a_travel_panel_with_the_kiss_point(runs):
    rows, figure, _ = runs["electromechanical"]
    axis = panel(figure, "travel [mm]")
    assert figure.axes[1] is axis
    assert not [a for a in figure.axes if a.get_ylabel() == "pressure [bar]"]
    fill_end_s, first_torque_s = expected_markers(rows)
    assert 0.2 < fill_end_s <= first_torque_s < 0.3
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]
    [kiss] = lines(axis, "kiss point")
    assert list(kiss.get_ydata()) == pytest.approx([2.0] * len(rows), rel=1e-12)  # mm
    [command] = lines(axis, "position command")
    assert max(command.get_ydata()) == pytest.approx(4.0)


def test_an_ideal_run_has_no_actuator_panel_and_its_figure_as_before(runs):
    _, figure, _ = runs["ideal"]
    assert len(figure.axes) == 6  # four panels, two with a right axis
    assert [axis.get_ylabel() for axis in figure.axes[:4]] == IDEAL_PANEL_LABELS
    assert list(figure.get_size_inches()) == [11.0, 11.0]
    for axis in figure.axes:
        assert not lines(axis, "end of fill") and not lines(axis, "kiss")


def test_a_driveline_has_a_panel_for_its_actuated_clutch_only(runs):
    rows, figure, _ = runs["mixed"]
    axis = panel(figure, "pressure [bar]")  # c1's; c2 is ideal
    # Speeds, then c1: actuator, force, slip; then c2: force, slip; then the right axes:
    # c1's piston stroke, and each clutch's torque and temperature.
    assert figure.axes[1] is axis and len(figure.axes) == 6 + 1 + 4
    assert [a.get_ylabel() for a in figure.axes[:6]] == [
        "speed [rad/s]", "pressure [bar]", "normal force [N]", "slip [rad/s]",
        "normal force [N]", "slip [rad/s]"]
    assert lines(axis, "c1 pressure command") and lines(axis, "c1 kiss pressure")
    assert not any(lines(a, "c2 pressure") or lines(a, "c2 kiss") for a in figure.axes)
    fill_end_s, first_torque_s = expected_markers(rows, "c1.")
    assert 0.0 < fill_end_s <= first_torque_s < 0.15
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]


def test_the_figure_is_written_as_built(runs, tmp_path):
    """write_run_plot saves what run_figure builds (the PNG `review --plot` writes)."""
    *_, run = runs["hydraulic"]
    path = write_run_plot(tmp_path / "h.png", "h", run, review(run))
    assert path.read_bytes()[:4] == b"\x89PNG"
