"""The review figure of a long run: min/max decimation that keeps every spike and every lock
at a bounded cost, and a figure readable at a glance (state lanes of their own, legends
beside the data, the Okabe-Ito palette, runs labelled by their bags' names, markers capped).
The figures are synthetic FigureRuns, checked on the matplotlib objects they are made of."""

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.colors import to_hex

from clutch_sim.analysis.decimate import MinMaxDecimator
from clutch_sim.analysis.figure_data import FigureRun
from clutch_sim.analysis.review_plot import MAX_MARKER_LINES, run_figure, write_run_plot
from clutch_sim.analysis.summary import Engagement, RunSummary
from clutch_sim.bag import BagError
from clutch_sim.config.params_file import load_params
from clutch_sim.run.signals import signal_names
from support import CONFIG

SINGLE = load_params(None)
DCT = load_params(CONFIG / "drivelines/dct.yaml")
# Okabe & Ito (2008), "Color Universal Design": the eight colours.
OKABE_ITO = {"#000000", "#e69f00", "#56b4e9", "#009e73", "#f0e442", "#0072b2", "#d55e00",
             "#cc79a7"}
STATE_LANES = ("locked", "engaged", "faulted")
MARKER_KINDS = {"engagement start", "lock", "unlock", "fault", "fault cleared", "end of fill",
                "first torque", "request"}
RATE_HZ = 1000.0


def lock_flags(samples: int, starts: list[int], lengths: list[int]) -> np.ndarray:
    flags = np.zeros(samples)
    for start, length in zip(starts, lengths, strict=True):
        flags[start:start + length] = 1.0
    return flags


def rises_s(time_s: np.ndarray, flags: np.ndarray) -> list[float]:
    """The times at which a 0/1 series turns 1."""
    return list(time_s[np.flatnonzero((flags[1:] == 1.0) & (flags[:-1] == 0.0)) + 1])


def decimated(time_s, values, columns, block=None) -> MinMaxDecimator:
    decimator = MinMaxDecimator(time_s[0], time_s[-1], columns)
    block = block or time_s.size
    for start in range(0, time_s.size, block):
        part = slice(start, start + block)
        decimator.add(time_s[part], {name: value[part] for name, value in values.items()})
    return decimator


# -- decimation ----------------------------------------------------------------------------

def test_a_one_sample_spike_and_every_lock_of_a_long_series_are_kept():
    samples, columns = 1_000_000, 500  # 2000 samples a column
    time_s = np.arange(samples) / RATE_HZ
    rng = np.random.default_rng(7)
    slip = np.sin(time_s / 50.0) + rng.normal(0.0, 0.01, samples)
    slip[612_345] = 40.0  # one sample
    # Locks at least two columns apart; one of them a single sample.
    starts = list(range(10_000, samples - 5000, 9_000))
    lengths = [1 if i == 5 else 3000 for i in range(len(starts))]
    locked = lock_flags(samples, starts, lengths)
    series = decimated(time_s, {"slip": slip, "locked": locked}, columns)
    spike_time_s, spike = series.series("slip")
    assert spike.max() == 40.0 and spike_time_s[spike.argmax()] == time_s[612_345]
    lock_time_s, lock = series.series("locked")
    assert rises_s(lock_time_s, lock) == list(time_s[starts])  # each lock at its first sample


def column_of(time_s, start_s, end_s, columns):
    """The column of each time, as MinMaxDecimator's docstring defines the grid."""
    return np.clip(np.floor((time_s - start_s) * (columns / (end_s - start_s))), 0,
                   columns - 1).astype(int)


def test_the_points_are_each_columns_exact_min_and_max_at_most_two_per_column():
    samples, columns = 100_000, 64
    time_s = np.arange(samples) / RATE_HZ
    value = np.random.default_rng(3).normal(size=samples)
    series = decimated(time_s, {"x": value}, columns)
    point_time_s, point = series.series("x")
    assert point.size <= 2 * columns
    assert np.all(np.diff(point_time_s) > 0.0)  # in the order they occurred
    # Each point is a sample, at its own time.
    assert np.array_equal(value[np.rint(point_time_s * RATE_HZ).astype(int)], point)
    sample_columns = column_of(time_s, time_s[0], time_s[-1], columns)
    point_columns = column_of(point_time_s, time_s[0], time_s[-1], columns)
    for column in range(columns):
        of_column = value[sample_columns == column]
        drawn = point[point_columns == column]
        assert (drawn.min(), drawn.max()) == (of_column.min(), of_column.max())
        assert drawn.size == 2


def test_blocks_split_anywhere_give_what_one_block_gives():
    samples, columns = 20_000, 37
    time_s = np.arange(samples) / RATE_HZ
    rng = np.random.default_rng(11)
    values = {"rounded": np.round(rng.normal(size=samples)),  # many ties to break
              "locked": lock_flags(samples, [100, 5000, 12_000], [50, 3000, 1]),
              "gappy": np.where(rng.random(samples) < 0.3, np.nan, rng.normal(size=samples))}
    whole = decimated(time_s, values, columns)
    cuts = np.r_[0, np.sort(rng.choice(samples, 40, replace=False)), samples]
    split = MinMaxDecimator(time_s[0], time_s[-1], columns)
    for start, end in zip(cuts[:-1], cuts[1:], strict=True):
        split.add(time_s[start:end], {name: value[start:end] for name, value in values.items()})
    single_samples = decimated(time_s, values, columns, block=1)
    for name in values:
        for other in (split, single_samples):
            assert all(np.array_equal(a, b) for a, b in zip(
                whole.series(name), other.series(name), strict=True)), name
    assert whole.names == tuple(values)


def test_nan_is_ignored_and_times_outside_the_span_go_to_the_end_columns():
    series = MinMaxDecimator(1.0, 2.0, columns=10)
    series.add(np.array([0.0, 1.0, 1.05, 1.5, 2.0, 3.0]),
               {"x": np.array([5.0, 1.0, np.nan, np.nan, 2.0, -4.0])})
    time_s, value = series.series("x")
    # Column 0 has 0.0 (before the span) and 1.0, its NaN at 1.05 ignored; the last has
    # 2.0 and 3.0 (after the span); the NaN at 1.5 leaves its column empty.
    assert list(time_s) == [0.0, 1.0, 2.0, 3.0]
    assert list(value) == [5.0, 1.0, 2.0, -4.0]


def test_a_column_whose_min_equals_its_max_gives_one_point():
    time_s = np.arange(1000) / RATE_HZ
    series = decimated(time_s, {"held": np.full(1000, 3.5)}, columns=10)
    point_time_s, point = series.series("held")
    assert list(point) == [3.5] * 10
    assert list(point_time_s) == list(time_s[::100])  # each column's first sample


# -- the figure ----------------------------------------------------------------------------

def figure_run(params=SINGLE, label="run", duration_s=1.0, values=None, summaries=None,
               events_s=(), columns=2000) -> FigureRun:
    """A synthetic run: every signal of the plant zero unless given in `values` (functions
    of the time)."""
    time_s = np.arange(round(duration_s * RATE_HZ) + 1) / RATE_HZ
    given = values or {}
    signals = {name: given[name](time_s) if name in given else np.zeros(time_s.size)
               for name in signal_names(params)}
    if summaries is None:
        clutches = [""] if params.driveline is None else [c.name for c in
                                                           params.driveline.clutches]
        summaries = {clutch: RunSummary() for clutch in clutches}
    return FigureRun(label, params, decimated(time_s, signals, columns), summaries, [],
                     list(events_s))


def data_axes(figure) -> list:
    """The panels and lanes (left axes, drawn), top to bottom."""
    left = [a for a in figure.axes if a.axison and a.yaxis.get_label_position() == "left"]
    return sorted(left, key=lambda a: -a.get_position().y0)


def by_ylabel(figure, ylabel: str):
    [axis] = [a for a in data_axes(figure) if a.get_ylabel() == ylabel]
    return axis


def drawn(figure) -> None:
    figure.draw_without_rendering()  # the layout done, the extents final


def is_marker(line) -> bool:
    return line.get_label() in MARKER_KINDS


def curves(axis) -> list:
    return [line for line in axis.get_lines() if not is_marker(line)]


def markers(figure) -> set[tuple[float, str]]:
    """(time, kind) of every marker line in the figure."""
    return {(float(line.get_xdata()[0]), line.get_label()) for axis in figure.axes
            for line in axis.get_lines() if is_marker(line)}


def test_each_state_is_a_lane_of_its_own_with_false_and_true_ticks():
    locks = lock_flags(1001, [300], [400])
    figure = run_figure([figure_run(values={"locked": lambda t: locks,
                                            "engaged": lambda t: (t > 0.2) * 1.0})], "run")
    drawn(figure)
    panels = data_axes(figure)
    assert [a.get_ylabel() for a in panels][3:] == list(STATE_LANES)
    for axis in panels:  # nothing overlapping
        others = [other for other in panels if other is not axis]
        assert not any(axis.get_window_extent().overlaps(o.get_window_extent())
                       for o in others)
    for state in STATE_LANES:
        lane = by_ylabel(figure, state)
        assert [t.get_text() for t in lane.get_yticklabels()] == ["false", "true"]
        assert list(lane.get_yticks()) == [0.0, 1.0]
        [line] = lane.get_lines()
        assert line.get_drawstyle() == "steps-post"
    [locked] = by_ylabel(figure, "locked").get_lines()
    assert rises_s(locked.get_xdata(), locked.get_ydata()) == [0.3]


def test_a_driveline_has_the_state_lanes_of_every_clutch():
    figure = run_figure([figure_run(DCT, values={"c2/faulted": lambda t: (t > 0.5) * 1.0})],
                        "dct")
    labels = [a.get_ylabel() for a in data_axes(figure)]
    for clutch in ("c1", "c2"):
        assert [label for label in labels if label.startswith(f"{clutch} ")] == [
            f"{clutch} {state}" for state in STATE_LANES]
    [faulted] = by_ylabel(figure, "c2 faulted").get_lines()
    assert rises_s(faulted.get_xdata(), faulted.get_ydata()) == [0.501]
    [c1_faulted] = by_ylabel(figure, "c1 faulted").get_lines()
    assert not c1_faulted.get_ydata().any()


def two_runs() -> list[FigureRun]:
    lock = RunSummary(lock_times_s=[0.4], engagements=[Engagement(0.1, 0.4, 0.4)])
    return [figure_run(label="engagement_0612", summaries={"": lock},
                       values={"base_speed": lambda t: 200.0 - 100.0 * t}),
            figure_run(label="breakaway_0613", duration_s=2.0,
                       values={"base_speed": lambda t: 150.0 - 50.0 * t})]


def test_legends_sit_outside_every_panel():
    figure = run_figure(two_runs(), "engagement_0612")
    drawn(figure)
    legends = [a.get_legend() for a in figure.axes if a.get_legend() is not None]
    assert len(legends) >= 5  # the panels', the first lane's (two runs), the events lane's
    for legend in legends:
        box = legend.get_window_extent()
        for axis in data_axes(figure):
            assert not box.overlaps(axis.get_window_extent()), axis.get_ylabel()


def test_every_colour_is_okabe_ito_and_a_panels_curves_differ_in_line_style():
    figure = run_figure([figure_run(DCT, summaries={
        "c1": RunSummary(lock_times_s=[0.2], fault_times_s=[0.3]),
        "c2": RunSummary(unlock_times_s=[0.5])}, events_s=[(0.6, "reset")])], "dct")
    colours = {to_hex(line.get_color()) for axis in figure.axes for line in axis.get_lines()}
    for axis in figure.axes:
        for collection in axis.collections:  # the lanes' fills, the events' ticks
            colours |= {to_hex(colour) for colour in collection.get_facecolor()}
            colours |= {to_hex(colour) for colour in collection.get_edgecolor()}
    assert colours and colours <= OKABE_ITO
    panels = [a for a in data_axes(figure) if "[" in a.get_ylabel()]  # not the lanes
    assert len(panels) == 5  # the shafts', then each clutch's two
    for panel in panels:
        twins = [a for a in figure.axes if a is not panel
                 and a.get_position().bounds == panel.get_position().bounds]
        lines = curves(panel) + [line for twin in twins for line in curves(twin)]
        assert len(lines) >= 2
        assert len({line.get_linestyle() for line in lines}) == len(lines)
        assert len({to_hex(line.get_color()) for line in lines}) == len(lines)


def test_compare_labels_each_run_by_its_bag_name_and_draws_it_apart():
    figure = run_figure(two_runs(), "engagement_0612")
    speeds = by_ylabel(figure, "speed [rad/s]")
    legend_texts = [text.get_text() for axis in figure.axes if axis.get_legend()
                    for text in axis.get_legend().get_texts()]
    assert "base speed (engagement_0612)" in legend_texts
    assert "base speed (breakaway_0613)" in legend_texts
    [mine] = [line for line in speeds.get_lines() if line.get_label()
              == "base speed (engagement_0612)"]
    [theirs] = [line for line in speeds.get_lines() if line.get_label()
                == "base speed (breakaway_0613)"]
    assert theirs.get_ydata()[-1] == 50.0 and mine.get_ydata()[-1] == 100.0
    assert (mine.get_linewidth(), mine.get_alpha()) != (theirs.get_linewidth(),
                                                        theirs.get_alpha())
    assert speeds.get_xlim() == (0.0, 2.0)  # both runs' spans


def test_unlocks_and_fault_clearings_are_marked_as_locks_and_faults_are():
    summary = RunSummary(lock_times_s=[0.2], unlock_times_s=[0.5], fault_times_s=[0.6],
                         fault_cleared_times_s=[0.8])
    figure = run_figure([figure_run(summaries={"": summary})], "run")
    expected = {(0.2, "lock"), (0.5, "unlock"), (0.6, "fault"), (0.8, "fault cleared")}
    assert markers(figure) == expected
    for ylabel in ("speed [rad/s]", "normal force [N]", "temperature [°C]"):
        axis = by_ylabel(figure, ylabel)
        assert {(float(line.get_xdata()[0]), line.get_label()) for line in axis.get_lines()
                if is_marker(line)} == expected
    events = by_ylabel(figure, "events")
    assert [t.get_text() for t in events.get_yticklabels()] == [
        "lock", "unlock", "fault", "fault cleared"]


def test_in_a_driveline_a_clutchs_markers_are_on_its_panels_and_requests_on_all():
    figure = run_figure([figure_run(DCT, summaries={
        "c1": RunSummary(lock_times_s=[0.2]), "c2": RunSummary(unlock_times_s=[0.5])},
        events_s=[(0.7, "trigger_fault")])], "dct")
    panels = [a for a in data_axes(figure) if a.get_ylabel().split(" ")[0] not in (
        "c1", "c2", "events")]  # not the lanes
    speeds, c1_panels, c2_panels = panels[0], panels[1:3], panels[3:5]
    assert [a.get_ylabel() for a in c1_panels] == ["normal force [N]", "slip [rad/s]"]

    def marked(axis) -> set:
        return {(float(line.get_xdata()[0]), line.get_label()) for line in axis.get_lines()
                if is_marker(line)}

    assert marked(speeds) == {(0.7, "request")}
    assert all(marked(a) == {(0.2, "lock"), (0.7, "request")} for a in c1_panels)
    assert all(marked(a) == {(0.5, "unlock"), (0.7, "request")} for a in c2_panels)
    events = by_ylabel(figure, "events")
    assert [t.get_text() for t in events.get_yticklabels()] == [
        "c1 lock", "c2 unlock", "trigger_fault"]


def test_markers_beyond_the_cap_are_counted_in_the_title_and_all_ticked_on_the_events_lane():
    locks_s = [round(0.5 + 0.01 * i, 3) for i in range(200)]
    summary = RunSummary(lock_times_s=locks_s, unlock_times_s=[t + 0.005 for t in locks_s],
                         fault_times_s=[1.5, 2.5],
                         engagements=[Engagement(0.1 * i) for i in range(1, 6)])
    figure = run_figure([figure_run(duration_s=3.0, summaries={"": summary},
                                    events_s=[(2.6, "reset")])], "long_run")
    total = 200 + 200 + 2 + 1 + 5
    # Whole kinds, faults and requests first: the locks and unlocks do not fit, the
    # engagement starts after them still do.
    assert markers(figure) == {(1.5, "fault"), (2.5, "fault"), (2.6, "request"),
                               *((0.1 * i, "engagement start") for i in range(1, 6))}
    assert figure.get_suptitle().splitlines() == [
        "long_run", f"8 of {total} markers drawn as lines; lock, unlock: ticks on the events "
        "lane only"]
    events = by_ylabel(figure, "events")
    ticks = [c for c in events.collections if isinstance(c, LineCollection)]
    assert sum(len(c.get_segments()) for c in ticks) == total


def test_a_kind_is_drawn_as_lines_up_to_the_cap_and_not_beyond():
    def lines_of(locks: int) -> int:
        summary = RunSummary(lock_times_s=[0.001 * i for i in range(locks)])
        return len(markers(run_figure([figure_run(summaries={"": summary})], "run")))

    cap = MAX_MARKER_LINES
    assert [lines_of(n) for n in (cap - 1, cap, cap + 1)] == [cap - 1, cap, 0]


def test_few_markers_are_all_drawn_and_the_title_is_the_bags_name():
    summary = RunSummary(lock_times_s=[0.3], engagements=[Engagement(0.1, 0.3, 0.3)])
    figure = run_figure([figure_run(summaries={"": summary})], "engagement_0612")
    assert markers(figure) == {(0.1, "engagement start"), (0.3, "lock")}
    assert figure.get_suptitle() == "engagement_0612"


def test_a_run_without_markers_has_no_events_lane():
    figure = run_figure([figure_run()], "quiet")
    assert "events" not in [a.get_ylabel() for a in data_axes(figure)]


def test_a_run_missing_topics_draws_what_it_has(tmp_path):
    """A bag recorded with only some of the topics (ros2 bag record): no line for the rest."""
    series = MinMaxDecimator(2.0, 2.0)
    series.add(np.array([2.0]), {"slip": np.array([-3.0]), "locked": np.array([1.0])})
    run = FigureRun("some_topics", SINGLE, series, {"": RunSummary()}, [])
    figure = run_figure([run], "some_topics")
    [slip] = by_ylabel(figure, "speed [rad/s]").get_lines()
    assert (slip.get_label(), list(slip.get_ydata())) == ("slip", [-3.0])
    assert not by_ylabel(figure, "faulted").get_lines()
    assert write_run_plot(tmp_path / "some.svg", [run], "some_topics").stat().st_size > 0


def test_an_unknown_image_extension_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError) as refused:
        write_run_plot(tmp_path / "run.bmp", [figure_run()], "run")
    message = str(refused.value)
    assert "\n" not in message and ".bmp" in message and ".png" in message
    assert not (tmp_path / "run.bmp").exists()


def test_a_compared_run_of_another_plant_is_refused():
    with pytest.raises(BagError, match="--compare dct_run: not the same plant as single_run"):
        run_figure([figure_run(label="single_run"), figure_run(DCT, label="dct_run")], "x")


def test_an_hour_at_1khz_decimates_and_renders_with_every_lock_and_the_spike(tmp_path):
    """3.6 M samples of 14 signals, streamed in blocks as a bag's chunks are read (about
    3 s to decimate and 2 s to render on the CI machine; not asserted)."""
    samples, block, columns = 3_600_000, 100_000, 2000
    spike_at = 2_345_678
    lock_starts = list(range(5000, samples, 7300))  # 4 columns apart, 2 s long
    lock_starts_s = [i / RATE_HZ for i in lock_starts]
    series = MinMaxDecimator(0.0, (samples - 1) / RATE_HZ, columns)
    names = signal_names(SINGLE)
    assert len(names) == 13
    for start in range(0, samples, block):
        index = np.arange(start, min(samples, start + block))
        time_s = index / RATE_HZ
        values = {name: np.sin(time_s / (k + 1.0)) for k, name in enumerate(names)}
        values["slip"] = np.where(index == spike_at, -500.0, values["slip"])
        in_lock = (index >= 5000) & ((index - 5000) % 7300 < 2000)
        values["locked"] = in_lock * 1.0
        values["command"] = np.zeros(index.size)  # the 14th: held command, not drawn
        series.add(time_s, values)
    run = FigureRun("hour", SINGLE, series, {"": RunSummary(lock_times_s=lock_starts_s)}, [])
    path = write_run_plot(tmp_path / "hour.png", [run], "hour")
    assert path.stat().st_size > 20_000
    figure = run_figure([run], "hour")
    for axis in figure.axes:
        assert all(len(line.get_xdata()) <= 2 * columns for line in curves(axis))
    [slip] = [line for line in by_ylabel(figure, "speed [rad/s]").get_lines()
              if line.get_label() == "slip"]
    assert slip.get_ydata().min() == -500.0
    [locked] = by_ylabel(figure, "locked").get_lines()
    assert rises_s(locked.get_xdata(), locked.get_ydata()) == lock_starts_s
