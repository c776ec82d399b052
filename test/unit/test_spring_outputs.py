"""A transmission's outputs beyond the model: the CSV columns of springs, losses and brakes,
the finite-output check, the signals a recording and its re-simulation compare, the state
topics and what the test kit decodes of them, the summary and the review figure, the
viewer layouts, and a brake (a clutch to ground) in diagnostics and joint commands."""

import csv

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

from clutch_sim.analysis.decimate import MinMaxDecimator
from clutch_sim.analysis.figure_data import FigureRun
from clutch_sim.analysis.review_plot import run_figure
from clutch_sim.analysis.summary import DrivelineSummaryBuilder, RunSummary, SpringSummary
from clutch_sim.config.parameters import validate
from clutch_sim.model.cone_clutch import ClutchSample
from clutch_sim.model.driveline import DrivelineSample, ShaftSample, SpringSample
from clutch_sim.model.stop import StateLimitError
from clutch_sim.run.csv_output import CSV_COLUMNS, CsvRows, CsvSink, csv_columns
from clutch_sim.run.joint_commands import joint_inputs, read_joint_commands
from clutch_sim.run.recording_names import run_topic_names, state_roles
from clutch_sim.run.session import Session, Tick, _checked
from clutch_sim.run.signals import signal_names, signals
from clutch_sim.run.viewer_layouts import foxglove_layout, layout_tabs
from msg_adapters.messages.state_messages import StateEncoder, state_types
from msg_adapters.testing.decoding import StateDecoder
from msg_adapters.testing.records import TopicRecords
from support import StubNode

# The example: a planetary, a brake, a clutch and a halfshaft spring to the wheel.
TRANSMISSION = {
    "driveline.shafts": ["sun", "ring", "carrier", "wheel"],
    "driveline.clutches": ["c_high", "b_low"], "driveline.gears": [],
    "driveline.planetaries": ["p1"], "driveline.springs": ["halfshaft"],
    "shafts.sun.inertia": 0.3, "shafts.sun.torque": 50.0, "shafts.ring.inertia": 0.02,
    "shafts.carrier.inertia": 0.05, "shafts.wheel.inertia": 1.5,
    "shafts.wheel.quadratic_drag": 0.02,
    "planetaries.p1.sun": "sun", "planetaries.p1.ring": "ring",
    "planetaries.p1.carrier": "carrier", "planetaries.p1.ratio": 1.5,
    "clutches.b_low.base": "ring", "clutches.b_low.follower": "ground",
    "clutches.c_high.base": "sun", "clutches.c_high.follower": "ring",
    "springs.halfshaft.base": "carrier", "springs.halfshaft.follower": "wheel",
    "springs.halfshaft.stiffness": 8000.0, "springs.halfshaft.damping": 5.0,
    "springs.halfshaft.initial_twist": 0.0}
PARAMS = validate(TRANSMISSION)
SHAFTS = ["sun", "ring", "carrier", "wheel"]
CLUTCHES = ["c_high", "b_low"]
SPRINGS = ["halfshaft"]
CLUTCH_COLUMNS = ["slip", "clutch_torque", "normal_force", "temperature", "power", "heat",
                  "locked", "engaged", "faulted", "shift_position"]


def constructed_sample(time_s: float = 0.25, torque_nm: float = -41.5,
                       twist_rad: float = -0.0052) -> DrivelineSample:
    """Outputs with a value of its own in every field, so a column mixed up shows."""
    shafts = tuple(ShaftSample(0.1 * (i + 1), 10.0 * (i + 1), 2.0 * (i + 1), 0.03 * (i + 1))
                   for i in range(4))
    clutches = (ClutchSample(-3.0, 12.5, 800.0, 310.0, 37.5, 4.25, False, True, False, 0.001),
                ClutchSample(0.0, -20.0, 1500.0, 305.0, 0.0, 1.5, True, True, False, 0.002))
    return DrivelineSample(time_s, shafts, clutches, (0.7, 0.9),
                           (SpringSample(torque_nm, twist_rad, 0.0625),))


# -- CSV -------------------------------------------------------------------------------------

def test_the_csv_columns_of_a_spring_driveline_are_the_contracts():
    assert list(csv_columns(PARAMS)) == [
        "time",
        "sun.angle", "sun.speed", "sun.dissipated",
        "ring.angle", "ring.speed", "ring.dissipated",
        "carrier.angle", "carrier.speed", "carrier.dissipated",
        "wheel.angle", "wheel.speed", "wheel.dissipated",
        *(f"c_high.{column}" for column in CLUTCH_COLUMNS), "c_high.drag_dissipated",
        *(f"b_low.{column}" for column in CLUTCH_COLUMNS), "b_low.drag_dissipated",
        "halfshaft.torque", "halfshaft.twist", "halfshaft.dissipated"]


def test_the_single_clutch_csv_is_unchanged():
    assert list(CSV_COLUMNS) == ["time", "base_speed", "follower_speed", *CLUTCH_COLUMNS]
    assert csv_columns(validate({})) == CSV_COLUMNS


def test_each_csv_value_is_in_its_named_column(tmp_path):
    sample = constructed_sample()
    sink = CsvSink(tmp_path / "run.csv", PARAMS)
    sink(Tick(sample.time_s, 0, [], [], sample, ()))
    sink.finish()
    [row] = list(csv.DictReader((tmp_path / "run.csv").open()))
    written = {name: float(text) for name, text in row.items()}
    assert written["time"] == 0.25
    for i, shaft in enumerate(SHAFTS):
        assert (written[f"{shaft}.angle"], written[f"{shaft}.speed"],
                written[f"{shaft}.dissipated"]) == sample.shafts[i][:2] + (
                    sample.shafts[i].dissipated_j,)
    assert (written["c_high.clutch_torque"], written["c_high.heat"],
            written["c_high.engaged"], written["c_high.drag_dissipated"]) == (12.5, 4.25, 1, 0.7)
    assert (written["b_low.locked"], written["b_low.normal_force"],
            written["b_low.drag_dissipated"]) == (1, 1500.0, 0.9)
    assert (written["halfshaft.torque"], written["halfshaft.twist"],
            written["halfshaft.dissipated"]) == (-41.5, -0.0052, 0.0625)


def test_a_row_of_the_real_plant_has_a_value_per_column():
    session = Session(PARAMS)
    session.tick()
    row = CsvRows(PARAMS).row(session.tick(5).sample)
    assert len(row) == len(csv_columns(PARAMS))
    assert all(np.isfinite(float(value)) for value in row)


# -- every output finite ---------------------------------------------------------------------

@pytest.mark.parametrize(("broken", "named"), [
    (lambda s: s._replace(springs=(s.springs[0]._replace(torque_nm=float("nan")),)),
     "output halfshaft.torque_nm is nan"),
    (lambda s: s._replace(springs=(s.springs[0]._replace(dissipated_j=float("inf")),)),
     "output halfshaft.dissipated_j is inf"),
    (lambda s: s._replace(clutch_drag_dissipated_j=(0.0, float("-inf"))),
     "output b_low.drag_dissipated_j is -inf"),
    (lambda s: s._replace(shafts=(*s.shafts[:3], s.shafts[3]._replace(dissipated_j=np.nan))),
     "output wheel.dissipated_j is nan"),
])
def test_a_non_finite_spring_or_loss_output_is_refused_by_name(broken, named):
    session = Session(PARAMS)
    sample = session.last_sample
    assert _checked(sample, session.plant) is sample
    with pytest.raises(StateLimitError, match=named):
        _checked(broken(sample), session.plant)


# -- signals, topics, the test kit -----------------------------------------------------------

def test_the_signals_name_each_springs_torque_and_twist():
    sample = constructed_sample()
    values = signals(sample, SHAFTS, CLUTCHES, spring_names=SPRINGS)
    assert tuple(values) == signal_names(PARAMS)  # one definition, the same order
    assert (values["halfshaft/torque"], values["halfshaft/twist"]) == (-41.5, -0.0052)
    assert values["b_low/locked"] == 1.0 and values["wheel.speed"] == 40.0


def test_a_spring_publishes_its_torque_and_twist_beside_the_clutches_topics():
    roles = state_roles(PARAMS)
    assert roles[-2:] == ("halfshaft/torque", "halfshaft/twist")
    assert {"b_low/clutch_torque", "b_low/locked", "b_low/temperature"} <= set(roles)
    types = state_types(PARAMS)
    assert types["halfshaft/torque"] is Float64 and types["halfshaft/twist"] is Float64
    names = run_topic_names("/clutch", "clutch_sim", PARAMS)
    assert names["halfshaft/torque"] == "/clutch/halfshaft/torque"
    assert names["halfshaft/twist"] == "/clutch/halfshaft/twist"
    encoded = StateEncoder(PARAMS, "clutch_sim").encode(constructed_sample())
    assert set(encoded) == set(roles)
    assert deserialize_message(encoded["halfshaft/torque"], Float64).data == -41.5
    assert deserialize_message(encoded["halfshaft/twist"], Float64).data == -0.0052
    joints = deserialize_message(encoded["joint_states"], types["joint_states"])
    assert list(joints.name) == SHAFTS  # ground has no joint
    assert list(joints.effort) == [2.0, 4.0, 6.0, 8.0]


def test_the_test_kit_gives_each_spring_by_name_in_a_state_and_a_history():
    encoder = StateEncoder(PARAMS, "clutch_sim")
    records = {role: TopicRecords() for role in state_types(PARAMS)}
    periods = [constructed_sample(0.001 * n, torque_nm=10.0 * n, twist_rad=-0.001 * n)
               for n in range(1, 4)]
    for seq, sample in enumerate(periods, 1):
        for role, data in encoder.encode(sample).items():
            records[role].append(data, seq)
    decoder = StateDecoder(state_types(PARAMS), tuple(SHAFTS), tuple(SPRINGS))
    state = decoder.state(records, {role: 2 for role in records})
    assert set(state.springs) == {"halfshaft"}
    assert (state.springs["halfshaft"].torque_nm, state.springs["halfshaft"].twist_rad) == (
        30.0, -0.003)
    assert set(state.clutches) == set(CLUTCHES)
    assert state.clutches["b_low"].locked and state.clutches["b_low"].torque_nm == -20.0
    history = decoder.history(records, {role: np.arange(3) for role in records})
    assert list(history.springs["halfshaft"].torque_nm) == [10.0, 20.0, 30.0]
    assert list(history.springs["halfshaft"].twist_rad) == [-0.001, -0.002, -0.003]
    empty = decoder.history(records, {role: np.arange(0) for role in records})
    assert len(empty.springs["halfshaft"].torque_nm) == 0


# -- the summary and the review figure -------------------------------------------------------

def spring_run() -> list[DrivelineSample]:
    """A shuffle: the spring torque 20 + 300 sin(2 pi 5 t) N m, its twist that / 8000 rad,
    over 0.5 s at 1 kHz (the extremes on ticks: at 50 and 150 ms)."""
    time_s = np.arange(501) * 1e-3
    torque_nm = 300.0 * np.sin(2 * np.pi * 5.0 * time_s) + 20.0
    return [constructed_sample(float(t), float(tau), float(tau) / 8000.0)
            for t, tau in zip(time_s, torque_nm, strict=True)]


def test_the_summary_gives_each_springs_peak_torque_and_twist_range_and_names_ground():
    builder = DrivelineSummaryBuilder(PARAMS.driveline)
    for sample in spring_run():
        builder.add(sample)
    summary = builder.spring_summaries["halfshaft"]
    assert summary.peak_torque_nm == pytest.approx(320.0, rel=1e-12)
    assert summary.min_twist_rad == pytest.approx(-280.0 / 8000.0, rel=1e-12)
    assert summary.max_twist_rad == pytest.approx(320.0 / 8000.0, rel=1e-12)
    text = builder.format()
    assert "clutch b_low (ring -> ground)" in text and "clutch c_high (sun -> ring)" in text
    assert "spring halfshaft (carrier -> wheel)" in text and "peak |torque| 320.0 N m" in text
    # The brake's own summary runs between the ring and ground, which stays at rest.
    brake = builder.builders[1].summary
    assert (brake.final_base_speed_rad_s, brake.final_follower_speed_rad_s) == (20.0, 0.0)


@pytest.mark.parametrize("cut", [1, 137, 500])
def test_a_springs_summary_is_the_same_in_blocks_split_anywhere(cut):
    samples = spring_run()
    torque_nm = np.array([s.springs[0].torque_nm for s in samples])
    twist_rad = np.array([s.springs[0].twist_rad for s in samples])
    torque_nm[300] = twist_rad[300] = np.nan  # a tick without the spring's messages
    one_by_one, in_blocks = DrivelineSummaryBuilder(PARAMS.driveline), SpringSummary()
    for sample in samples[:300] + samples[301:]:
        one_by_one.add(sample)
    in_blocks.add_block(torque_nm[:cut], twist_rad[:cut])
    in_blocks.add_block(torque_nm[cut:], twist_rad[cut:])
    assert in_blocks == one_by_one.spring_summaries["halfshaft"]


def test_a_spring_without_samples_says_so():
    summary = SpringSummary()
    summary.add_block(np.full(3, np.nan), np.full(3, np.nan))
    assert summary.peak_torque_nm is None and summary.format() == "no samples"


def test_the_review_figure_draws_the_spring_torques_in_a_panel_of_their_own():
    samples = spring_run()
    time_s = np.array([s.time_s for s in samples])
    series = MinMaxDecimator(0.0, 0.5, 1000)
    series.add(time_s, {name: np.array([signals(s, SHAFTS, CLUTCHES,
                                                spring_names=SPRINGS)[name] for s in samples])
                        for name in signal_names(PARAMS)})
    run = FigureRun("shuffle", PARAMS, series, {c: RunSummary() for c in CLUTCHES}, [])
    figure = run_figure([run], "shuffle")
    [panel] = [a for a in figure.axes if a.get_ylabel() == "spring torque [N m]"]
    [torque] = panel.get_lines()
    assert torque.get_label() == "halfshaft torque"
    assert max(torque.get_ydata()) == pytest.approx(320.0, rel=1e-12)
    [twist_axis] = [a for a in figure.axes if a.get_ylabel() == "spring twist [rad]"]
    [twist] = twist_axis.get_lines()
    assert min(twist.get_ydata()) == pytest.approx(-280.0 / 8000.0, rel=1e-12)
    speeds = [a for a in figure.axes if a.get_ylabel() == "speed [rad/s]"]
    assert [line.get_label() for line in speeds[0].get_lines()] == SHAFTS


# -- viewer layouts --------------------------------------------------------------------------

def test_the_layouts_have_a_springs_tab_and_a_brake_plots_its_one_shaft():
    tabs = {tab.title: tab for tab in layout_tabs(PARAMS)}
    assert list(tabs) == ["shafts", "springs", "clutch c_high", "clutch b_low"]
    springs = {panel.title: [(s.label, s.topic, s.field) for s in panel.series]
               for panel in tabs["springs"].plots}
    assert springs == {
        "spring torques (N m)": [("halfshaft torque", "/clutch/halfshaft/torque", "data")],
        "spring twists (rad)": [("halfshaft twist", "/clutch/halfshaft/twist", "data")]}
    brake_speeds = tabs["clutch b_low"].plots[0]
    assert [s.label for s in brake_speeds.series] == ["ring speed", "slip"]
    assert brake_speeds.series[0].joint == (1, "ring")
    published = set(run_topic_names("/clutch", "clutch_sim", PARAMS).values())
    paths = [path["value"] for config in foxglove_layout(PARAMS)["configById"].values()
             for path in config.get("paths", ())]
    assert {path.partition(".")[0] for path in paths} <= published


# -- a brake: diagnostics and joint commands -------------------------------------------------

def test_a_brake_has_its_own_diagnostics_status():
    from clutch_sim.run.commands import CommandHealth
    from clutch_sim.run.loop_health import LoopHealth
    from msg_adapters.diagnostics import diagnostics_message

    message = diagnostics_message(StubNode(CLUTCHES), constructed_sample(), CommandHealth(),
                                  LoopHealth(1_000_000), "lockstep", "", "")
    statuses = {status.name: status for status in message.status}
    brake = statuses["/clutch/clutch_sim: clutch b_low"]
    assert brake.message == "locked"
    assert {pair.key: pair.value for pair in brake.values}["heat_j"] == "1.5"
    assert statuses["/clutch/clutch_sim: clutch c_high"].message == "unlocked"


def test_joint_commands_map_to_the_shafts_and_to_a_brake_like_any_clutch():
    session = Session(PARAMS)
    commands = read_joint_commands(PARAMS, ["ground", "sun", "b_low", "c_high"], [], [],
                                   [800.0, 1200.0])
    assert commands.unknown == ("ground",) and not commands.refusal
    assert commands.efforts == (("b_low", 800.0), ("c_high", 1200.0))
    assert joint_inputs(PARAMS, session.plant, [*commands.efforts, ("sun", 40.0)]) == [
        ("b_low/normal_force", 800.0), ("c_high/normal_force", 1200.0), ("sun/torque", 40.0)]
