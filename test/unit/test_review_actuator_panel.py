"""The review figure's actuator panels, checked on the matplotlib objects the figure is built
of: for a clutch with an actuator model, a panel with its command, its response and the kiss
point as a line, and the end of fill and the first torque marked where the FigureRun says;
no panel for an ideal clutch. Each FigureRun is filled from a short headless run of the
shipped actuator examples, its samples fed to the decimator in blocks as a bag reader would,
and its marks found from the samples here on their own."""

from collections import defaultdict

import numpy as np
import pytest
from test_review_plot import by_ylabel, data_axes

from clutch_sim.analysis.decimate import MinMaxDecimator
from clutch_sim.analysis.figure_data import ActuatorMarks, FigureRun
from clutch_sim.analysis.review_plot import run_figure, write_run_plot
from clutch_sim.analysis.summary import DrivelineSummaryBuilder, SummaryBuilder
from clutch_sim.config.actuator_commands import actuator_command
from clutch_sim.config.driveline import clutch_prefixes
from clutch_sim.config.params_file import load_params
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.scenario import load_scenario, parse_scenario
from clutch_sim.run.signals import signals
from support import CONFIG

HYDRAULIC = ("actuators/hydraulic_wet_clutch.yaml",
             "actuators/scenarios/hydraulic_fill_and_ramp.yaml")
ELECTROMECHANICAL = ("actuators/electromechanical_dry_clutch.yaml",
                     "actuators/scenarios/electromechanical_travel_ramp.yaml")
IDEAL = ("cone_clutch.yaml", "scenarios/engagement.yaml")
# The DCT with c1 hydraulic and c2 ideal (its own actuator section overrides the top
# level's): a launch on c1 alone, 0.4 s.
C2 = "c2: {base: engine, follower: even, thermal: {mass: 60.0}"
MIXED_LAUNCH = {"duration": 0.4, "inputs": {
    "c1/pressure_command": [[0.0, 0.0], [0.001, 8.0e+5], [0.05, 8.0e+5], [0.051, 2.0e+5],
                            [0.08, 2.0e+5], [0.2, 2.6e+6]],
    "engine/torque": {"step": {"height": 120.0, "start_time": 0.05}}}}
BLOCK_SAMPLES = 128  # blocks that split the runs mid-column, as a bag's chunks do
COLUMNS = 4000  # more than the samples: every sample is drawn as it is


class Recorder:
    """A tick observer keeping every published signal and, per actuated clutch, the command
    the plant holds (the last accepted, the headless runner has no timeout)."""

    def __init__(self, params):
        self.params = params
        self.held = command_defaults(params)
        driveline = params.driveline
        self.shafts = [s.name for s in driveline.shafts] if driveline else []
        self.clutches = [c.name for c in driveline.clutches] if driveline else []
        self.summary = SummaryBuilder() if driveline is None else DrivelineSummaryBuilder(
            driveline)
        self.time_s: list[float] = []
        self.values: dict[str, list[float]] = defaultdict(list)

    def __call__(self, tick) -> None:
        self.held.update(tick.commands)
        self.summary.add(tick.sample)
        self.time_s.append(tick.time_s)
        values = signals(tick.sample, self.shafts, self.clutches, tick.actuators)
        for prefix, clutch in clutch_prefixes(self.params):
            if actuator_command(clutch):
                values[f"{prefix}command"] = self.held[prefix + actuator_command(clutch)]
        for name, value in values.items():
            self.values[name].append(value)

    def column(self, name: str) -> np.ndarray:
        return np.array(self.values[name])

    def figure_run(self, label: str) -> FigureRun:
        time_s = np.array(self.time_s)
        series = MinMaxDecimator(time_s[0], time_s[-1], COLUMNS)
        for start in range(0, time_s.size, BLOCK_SAMPLES):
            block = slice(start, start + BLOCK_SAMPLES)
            series.add(time_s[block], {name: self.column(name)[block] for name in self.values})
        return FigureRun(label, self.params, series, self.summaries(), self.actuator_marks())

    def summaries(self) -> dict:
        if self.params.driveline is None:
            return {"": self.summary.summary}
        return {name: builder.summary for name, builder
                in zip(self.clutches, self.summary.builders, strict=True)}

    def actuator_marks(self) -> list[ActuatorMarks]:
        """The end of fill: the actuator reaching its kiss point; the first torque: the
        clutch becoming engaged."""
        return [ActuatorMarks(prefix.rstrip("/"), clutch["actuator.model"],
                              actuator_command(clutch),
                              self.rises(self.column(f"{prefix}actuator_position")
                                         >= self.column(f"{prefix}kiss_point")),
                              self.rises(self.column(f"{prefix}engaged") == 1.0))
                for prefix, clutch in clutch_prefixes(self.params) if actuator_command(clutch)]

    def rises(self, flags: np.ndarray) -> list[float]:
        return [self.time_s[i] for i in np.flatnonzero(flags[1:] & ~flags[:-1]) + 1]


def simulate(params, scenario) -> Recorder:
    recorder = Recorder(params)
    run_scenario(params, scenario, recorder)
    return recorder


@pytest.fixture(scope="module")
def runs():
    """name -> (its recorder, its figure)."""
    made = {}
    for name, (params, scenario) in {"hydraulic": HYDRAULIC, "electromechanical":
                                     ELECTROMECHANICAL, "ideal": IDEAL}.items():
        made[name] = simulate(load_params(CONFIG / params), load_scenario(CONFIG / scenario))
    dct = load_params(CONFIG / "drivelines/dct_hydraulic.yaml",
                      {"clutches.c2.actuator.model": "ideal"})
    made["mixed"] = simulate(dct, parse_scenario(MIXED_LAUNCH))
    return {name: (recorder, run_figure([recorder.figure_run(name)], name))
            for name, recorder in made.items()}


def panel_labels(figure) -> list[str]:
    return [axis.get_ylabel() for axis in data_axes(figure)]


def lines(axis, label: str) -> list:
    return [line for line in axis.get_lines() if line.get_label().startswith(label)]


def marker_times(axis, what: str) -> list[float]:
    """The times of the vertical marker lines labelled `what`."""
    times = []
    for line in lines(axis, what):
        start, end = line.get_xdata()
        assert start == end  # vertical
        times.append(float(start))
    return times


def test_a_hydraulic_run_has_its_panel_after_the_speeds_with_kiss_pressure_and_markers(runs):
    recorder, figure = runs["hydraulic"]
    assert panel_labels(figure)[:4] == ["speed [rad/s]", "pressure [bar]", "normal force [N]",
                                        "temperature [°C]"]
    axis = by_ylabel(figure, "pressure [bar]")
    [marks] = recorder.actuator_marks()
    [fill_end_s], [first_torque_s] = marks.fill_ends_s, marks.first_torques_s
    assert 0.12 < fill_end_s <= first_torque_s < 0.2  # the scenario's fill, not t = 0
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]
    [kiss] = lines(axis, "kiss pressure")
    assert list(kiss.get_ydata()) == pytest.approx([1.3] * len(recorder.time_s), rel=1e-12)
    [command] = lines(axis, "pressure command")
    assert command.get_drawstyle() == "steps-post"  # held between commands
    assert max(command.get_ydata()) == pytest.approx(16.0)  # the ramp's end, bar
    assert command.get_ydata()[60] == pytest.approx(8.0)  # the fill pulse, at 0.06 s
    [chamber] = lines(axis, "chamber pressure")
    assert list(chamber.get_ydata()) == pytest.approx(
        list(recorder.column("actuator_pressure") * 1e-5), rel=1e-12)
    # The piston stroke on the panel's right axis, in mm.
    [stroke_axis] = [a for a in figure.axes if a.get_ylabel() == "piston stroke [mm]"]
    [stroke] = lines(stroke_axis, "piston stroke")
    assert max(stroke.get_ydata()) == pytest.approx(1.5)


def test_an_electromechanical_run_has_a_travel_panel_with_the_kiss_point(runs):
    recorder, figure = runs["electromechanical"]
    assert panel_labels(figure)[:2] == ["speed [rad/s]", "travel [mm]"]
    assert "pressure [bar]" not in panel_labels(figure)
    axis = by_ylabel(figure, "travel [mm]")
    [marks] = recorder.actuator_marks()
    [fill_end_s], [first_torque_s] = marks.fill_ends_s, marks.first_torques_s
    assert 0.2 < fill_end_s <= first_torque_s < 0.3
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]
    [kiss] = lines(axis, "kiss point")
    assert list(kiss.get_ydata()) == pytest.approx([2.0] * len(recorder.time_s), rel=1e-12)
    [command] = lines(axis, "position command")
    assert max(command.get_ydata()) == pytest.approx(4.0)


def test_an_ideal_run_has_no_actuator_panel(runs):
    _, figure = runs["ideal"]
    assert panel_labels(figure) == ["speed [rad/s]", "normal force [N]", "temperature [°C]",
                                    "locked", "engaged", "faulted", "events"]
    for axis in figure.axes:
        assert not lines(axis, "end of fill") and not lines(axis, "kiss")


def test_a_driveline_has_a_panel_for_its_actuated_clutch_only(runs):
    recorder, figure = runs["mixed"]
    lanes = ["locked", "engaged", "faulted"]
    assert panel_labels(figure) == [
        "speed [rad/s]", "pressure [bar]", "normal force [N]", "slip [rad/s]",
        *(f"c1 {lane}" for lane in lanes), "normal force [N]", "slip [rad/s]",
        *(f"c2 {lane}" for lane in lanes), "events"]
    axis = by_ylabel(figure, "pressure [bar]")  # c1's; c2 is ideal
    assert lines(axis, "c1 pressure command") and lines(axis, "c1 kiss pressure")
    assert not any(lines(a, "c2 pressure") or lines(a, "c2 kiss") for a in figure.axes)
    [marks] = recorder.actuator_marks()
    assert marks.clutch == "c1"
    [fill_end_s], [first_torque_s] = marks.fill_ends_s, marks.first_torques_s
    assert 0.0 < fill_end_s <= first_torque_s < 0.15
    assert marker_times(axis, "end of fill") == [fill_end_s]
    assert marker_times(axis, "first torque") == [first_torque_s]


def test_a_compared_run_without_the_actuator_model_draws_none_on_its_panel(runs):
    hydraulic, _ = runs["hydraulic"]
    ideal, _ = runs["ideal"]
    figure = run_figure([hydraulic.figure_run("wet"), ideal.figure_run("dry")], "wet")
    axis = by_ylabel(figure, "pressure [bar]")
    assert lines(axis, "pressure command (wet)") and not lines(axis, "pressure command (dry)")
    speeds = by_ylabel(figure, "speed [rad/s]")  # both runs elsewhere
    assert lines(speeds, "slip (wet)") and lines(speeds, "slip (dry)")


def test_the_figure_is_written_as_a_png(runs, tmp_path):
    recorder, _ = runs["hydraulic"]
    path = write_run_plot(tmp_path / "h.png", [recorder.figure_run("h")], "h")
    assert path == tmp_path / "h.png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
