"""Impairments in a headless run (clutch_sim.run.impairment_run): the CSV's impaired columns
as published beside their exact values, each effect against its definition through the whole
run, the command link against its closed form, and what is refused until the node and the
bags apply them."""

import csv
import io
import math

import pytest

from clutch_sim.config.params_file import load_params
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.controller_loop import ControllerInLoop
from clutch_sim.run.csv_output import CsvRows, csv_columns
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.impairment_run import (
    CommandImpairments,
    ImpairedCsv,
    StateImpairments,
    signal_reader,
)
from clutch_sim.run.impairment_streams import ImpairmentStream
from clutch_sim.run.impairment_topics import check_impairments
from clutch_sim.run.joint_commands import JointCommands
from clutch_sim.run.scenario import parse_scenario
from clutch_sim.run.session import Event, Session
from clutch_sim.run.signals import signals
from clutch_sim.sim_time import to_s
from support import CONFIG

ENGAGEMENT = {"duration": 0.5, "initial": {"base_speed": 200.0},
              "inputs": {"normal_force": [[0.0, 0.0], [0.3, 1500.0]]}}
PERIODS = 501  # t = 0 to 0.5 s at 1 kHz


def impaired(name: str, topic: str, **settings) -> dict:
    return {"impairments.names": [name], f"impairments.{name}.topic": topic,
            **{f"impairments.{name}.{key}": value for key, value in settings.items()}}


def csv_rows(overrides: dict, scenario: dict = ENGAGEMENT, base: str | None = None):
    """The CSV rows (dicts of floats) of a headless run with these parameters, and its
    header, as `clutch-sim simulate --csv` writes them."""
    params = load_params(base, overrides)
    impairments = StateImpairments(params)
    columns, rows = csv_columns(params), CsvRows(params)
    table = ImpairedCsv(columns, impairments) if impairments else None
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(columns if table is None else table.header)

    def write(tick) -> None:
        row = rows.row(tick.sample, tick.actuators)
        writer.writerow(row if table is None else table.row(row, impairments.period(tick)))

    run_scenario(params, parse_scenario(scenario), write)
    reader = csv.reader(io.StringIO(text.getvalue()))
    header = next(reader)
    return header, [dict(zip(header, map(float, cells), strict=True)) for cells in reader]


def column(rows, name: str) -> list[float]:
    return [row[name] for row in rows]


def test_a_bias_is_added_exactly_and_the_truth_follows_its_column():
    header, rows = csv_rows(impaired("speed", "joint_states", field="velocity",
                                     joint="base_shaft", bias=0.2))
    assert header[:4] == ["time", "base_speed", "base_speed.truth", "follower_speed"]
    assert len(rows) == PERIODS
    for row in rows:
        assert row["base_speed"] == row["base_speed.truth"] + 0.2
    assert rows[-1]["base_speed.truth"] < 200.0  # the clutch engaged: the truth moves


def test_quantisation_rounds_to_its_step_ties_to_even():
    step = 2.0 * math.pi / 60.0  # 1 rpm
    _, rows = csv_rows(impaired("speed", "joint_states", field="velocity",
                                joint="follower_shaft", quantization=step))
    for row in rows:
        assert row["follower_speed"] == step * round(row["follower_speed.truth"] / step)
    assert len(set(column(rows, "follower_speed"))) > 5


def test_noise_has_its_standard_deviation_and_no_mean():
    # The base shaft coasts at 200 rad/s (no force): 10,000 periods of noise around it.
    _, rows = csv_rows(impaired("speed", "joint_states", field="velocity", joint="base_shaft",
                                noise_std=0.5, seed=4),
                       {"duration": 9.999, "initial": {"base_speed": 200.0}})
    errors = [row["base_speed"] - row["base_speed.truth"] for row in rows]
    mean = sum(errors) / len(errors)
    std = math.sqrt(sum((e - mean) ** 2 for e in errors) / (len(errors) - 1))
    assert len(errors) == 10_000
    assert abs(std - 0.5) <= 0.03 * 0.5
    assert abs(mean) <= 3 * 0.5 / math.sqrt(len(errors))


def test_a_delayed_and_held_estimate_lags_and_steps_exactly():
    header, rows = csv_rows(impaired("estimate", "clutch_torque", field="data",
                                     hold_periods=10, delay=0.005))
    truth, published = column(rows, "clutch_torque.truth"), column(rows, "clutch_torque")
    for n, value in enumerate(published):
        # Held at every 10th period's value, and 5 periods late; the queue starts full of
        # the first sample (period 0).
        source = max(n - 5, 0)
        assert value == truth[10 * (source // 10)], n
    assert "clutch_torque.dropped" not in header  # a delay alone drops nothing
    assert max(truth) > 0.0


def test_a_dropped_message_repeats_the_last_published_value_and_is_marked():
    name, seed, rate = "link", 5, 0.3
    _, rows = csv_rows(impaired(name, "slip", drop_rate=rate, seed=seed))
    stream = ImpairmentStream(seed, name)
    expected_drops = [stream.uniform(k) < rate for k in range(PERIODS)]
    assert [bool(row["slip.dropped"]) for row in rows] == expected_drops
    assert 0.2 * PERIODS < sum(expected_drops) < 0.4 * PERIODS
    last = None
    for row in rows:
        if row["slip.dropped"]:
            assert row["slip"] == (last if last is not None else row["slip.truth"])
        else:
            assert row["slip"] == row["slip.truth"]
        last = row["slip"]


def test_the_temperature_is_impaired_in_celsius_and_shown_in_kelvin():
    _, rows = csv_rows(impaired("thermo", "temperature", field="temperature", bias=1.5))
    for row in rows:
        assert row["temperature"] == pytest.approx(row["temperature.truth"] + 1.5, abs=1e-9)


def test_a_field_without_a_column_gets_one_after_the_others():
    header, rows = csv_rows(impaired("encoder", "joint_states", field="position",
                                     joint="follower_shaft", bias=0.01))
    assert header[-2:] == ["follower_angle", "follower_angle.truth"]
    assert all(row["follower_angle"] == row["follower_angle.truth"] + 0.01 for row in rows)


def test_a_driveline_names_its_columns_by_shaft_and_clutch():
    header, rows = csv_rows({**impaired("sensor", "joint_states", field="velocity",
                                        joint="output", bias=-0.5),
                             "impairments.names": ["sensor", "estimate"],
                             "impairments.estimate.topic": "c1/clutch_torque",
                             "impairments.estimate.delay": 0.003},
                            {"duration": 0.2}, base=str(CONFIG / "drivelines" / "dct.yaml"))
    assert "output.speed.truth" in header and "c1.clutch_torque.truth" in header
    assert all(row["output.speed"] == row["output.speed.truth"] - 0.5 for row in rows)
    truth = column(rows, "c1.clutch_torque.truth")
    assert column(rows, "c1.clutch_torque") == [truth[max(n - 3, 0)] for n in range(len(rows))]


def test_a_command_link_delays_and_drops_a_ramp_sent_every_period():
    # The scenario's ramp goes through the link every period: what the plant applies at
    # period n is the ramp at n - 4, unless that period's draw dropped it.
    name, seed, rate, delay = "force_link", 3, 0.2, 4
    params = load_params(None, impaired(name, "normal_force", delay=delay * 1e-3,
                                        drop_rate=rate, seed=seed))
    ramp = {"duration": 0.3, "inputs": {"normal_force": [[0.0, 0.0], [0.3, 3000.0]]}}
    applied, times_s = {}, []

    def observe(tick) -> None:
        times_s.append(tick.time_s)
        for name_, value in tick.commands:
            if name_ == "normal_force":
                applied[len(times_s) - 1] = value

    scenario = parse_scenario(ramp)
    run_scenario(params, scenario, observe)
    stream = ImpairmentStream(seed, name)
    dropped = [stream.uniform(k) < rate for k in range(301)]
    expected = {n + delay: scenario.inputs_at(times_s[n], {"normal_force": 0.0})["normal_force"]
                for n in range(301 - delay) if not dropped[n]}
    assert applied == expected
    assert 0 < sum(dropped) < 301


def test_repeated_runs_are_bit_identical():
    overrides = {**impaired("speed", "joint_states", field="velocity", joint="base_shaft",
                            noise_std=0.5, drop_rate=0.1, seed=9)}
    assert csv_rows(overrides) == csv_rows(overrides)


def test_without_impairments_the_csv_is_the_plain_one():
    header, rows = csv_rows({})
    assert tuple(header) == csv_columns(load_params(None))
    assert not any(name.endswith((".truth", ".dropped")) for name in header)


def test_the_shipped_realistic_sensors_load_as_the_issue_describes():
    params = load_params(CONFIG / "impairments" / "realistic_sensors.yaml")
    by_name = {item.name: item for item in params.impairments.items}
    speeds = [item for item in by_name.values() if item.field == "velocity"]
    assert {item.joint for item in speeds} == {"base_shaft", "follower_shaft"}
    assert all(item.bias == 0.2 and item.noise_std == 0.5
               and item.quantization == 2.0 * math.pi / 60.0 for item in speeds)
    torque = next(item for item in by_name.values() if item.topic == "clutch_torque")
    assert (torque.hold_periods, torque.delay_periods) == (10, 5)
    link = next(item for item in by_name.values() if item.topic == "normal_force")
    assert (link.delay_periods, link.drop_rate, link.field) == (2, 0.001, "")


class Recording:
    """A controller that holds the clutch open and keeps every state it is given."""

    command_names = ("normal_force",)

    def __init__(self):
        self.states = []

    def commands(self, state):
        self.states.append(state)
        return {"normal_force": 0.0}


def closed_loop_states(overrides: dict, duration_s: float = 0.2) -> list:
    params = load_params(None, {"initial.base_speed": 200.0, **overrides})
    scenario = parse_scenario({"duration": duration_s})
    controller = Recording()
    exact = []
    run_scenario(params, scenario, lambda tick: exact.append(tick.sample),
                 controller=ControllerInLoop(controller, "test:recording", params, scenario))
    return controller.states, exact


def test_a_headless_controller_is_given_the_states_as_impaired_and_the_truth():
    states, exact = closed_loop_states(impaired("speed", "joint_states", field="velocity",
                                                joint="base_shaft", bias=0.25))
    assert len(states) == len(exact) - 1 == 200  # the last state is not answered
    for state, sample in zip(states, exact, strict=False):
        assert state.base_speed_rad_s == sample.base_speed_rad_s + 0.25
        assert state.truth == {"speed": sample.base_speed_rad_s}
        assert state.follower_speed_rad_s == sample.follower_speed_rad_s  # not impaired


def test_a_dropped_joint_states_reaches_no_controller():
    name, seed, rate = "bus", 6, 0.25
    states, _ = closed_loop_states(impaired(name, "joint_states", drop_rate=rate, seed=seed))
    stream = ImpairmentStream(seed, name)
    delivered = [n for n in range(200) if not stream.uniform(n) < rate]
    assert [state.stamp_ns // 1_000_000 for state in states] == delivered
    assert 100 < len(delivered) < 200


def test_a_delayed_joint_states_reaches_the_controller_with_its_samples_stamp():
    states, exact = closed_loop_states(impaired("bus", "joint_states", delay=0.003))
    for n, state in enumerate(states):
        source = max(n - 3, 0)  # the queue starts full of the first sample
        assert state.stamp_ns == source * 1_000_000 and state.time_s == to_s(state.stamp_ns)
        assert state.base_speed_rad_s == exact[source].base_speed_rad_s
        assert state.clutch.slip_rad_s == exact[n].slip_rad_s  # slip is its own topic


def test_after_a_reset_the_scenarios_inputs_apply_again():
    # The reset puts the plant back on its defaults: a constant input is sent again, with
    # or without a link on it.
    scenario = {"duration": 0.2, "initial": {"base_speed": 200.0},
                "inputs": {"normal_force": [[0.0, 500.0]]},
                "events": [{"time": 0.1, "action": "reset"}]}
    for overrides in ({}, impaired("link", "normal_force", drop_rate=1e-12)):
        _, rows = csv_rows(overrides, scenario)
        after = [row for row in rows if row["time"] > 0.1 + 1e-9]
        assert after and all(row["normal_force"] == 500.0 for row in after), overrides
        assert after[-1]["base_speed"] < after[0]["base_speed"] < 200.0  # it brakes again


def test_a_non_finite_command_passes_its_value_effects_to_be_rejected_and_counted():
    """The value effects' finite fallback (the last finite value) must not turn a
    controller's NaN into a command the plant applies."""
    params = load_params(None, {"impairments.names": ["force_bias"],
                                "impairments.force_bias.topic": "normal_force",
                                "impairments.force_bias.field": "data",
                                "impairments.force_bias.bias": 5.0})
    session, links = Session(params), CommandImpairments(params)
    session.tick()
    for value in (100.0, math.nan, math.inf):
        links.receive("normal_force", value)
        for name, delivered in links.period(session.time_s):
            session.receive(name, delivered)
        session.tick()
    assert session.last_sample.normal_force_n == 105.0  # the biased 100 N, kept
    assert session.commands.health.rejected == {"normal_force": 2}


def test_value_effects_and_another_impairments_link_on_one_command_both_act():
    """One impairment changes a command's value, another delays and drops it (one per field,
    one with message effects per topic): period n applies the value sent at n - 2 with the
    noise of its own period and stream, unless the link's uniform of that period dropped
    it."""
    params = load_params(None, {
        "impairments.names": ["force_noise", "force_link"],
        **{f"impairments.force_noise.{key}": value for key, value in (
            ("topic", "normal_force"), ("field", "data"), ("noise_std", 3.0), ("seed", 5))},
        **{f"impairments.force_link.{key}": value for key, value in (
            ("topic", "normal_force"), ("delay", 0.002), ("drop_rate", 0.3), ("seed", 6))}})
    check_impairments(params)
    links = CommandImpairments(params)
    applied, dropped = [], []
    for k in range(300):
        links.receive("normal_force", 10.0 * k)
        applied.append(links.period(k * 1e-3))
        dropped.append(links.dropped)
    noise, link = ImpairmentStream(5, "force_noise"), ImpairmentStream(6, "force_link")
    kept = [link.uniform(k) >= 0.3 for k in range(300)]
    assert dropped == [[] if keep else ["force_link"] for keep in kept]
    assert 50 < kept.count(False) < 130
    for n, delivered in enumerate(applied):
        j = n - 2
        assert delivered == ([("normal_force", 10.0 * j + 3.0 * noise.normal(j))]
                             if j >= 0 and kept[j] else []), n


def test_joint_commands_value_effects_change_their_joint_only():
    """An effort impairment changes its joint's effort in each message, leaves the other
    joints' and a refused message as they are, and passes a non-finite effort on for the
    plant to reject."""
    params = load_params(None, {
        "joints.effort_command_joints": ["base_shaft", "clutch_actuator"],
        "impairments.names": ["force_bias"], "impairments.force_bias.topic": "joint_commands",
        "impairments.force_bias.field": "effort", "impairments.force_bias.joint":
        "clutch_actuator", "impairments.force_bias.bias": 5.0})
    check_impairments(params)
    links = CommandImpairments(params)
    refused = JointCommands(refusal="names a joint twice")
    for actuator_n in (100.0, math.nan):
        links.receive("joint_commands", JointCommands(
            efforts=(("base_shaft", 1.0), ("clutch_actuator", actuator_n))))
    links.receive("joint_commands", refused)
    (_, biased), (_, not_finite), (_, as_refused) = links.period(0.0)
    assert biased == JointCommands(efforts=(("base_shaft", 1.0), ("clutch_actuator", 105.0)))
    assert not_finite.efforts[0] == ("base_shaft", 1.0) and math.isnan(not_finite.efforts[1][1])
    assert as_refused == refused


@pytest.mark.parametrize("params_file", [
    None, "actuators/hydraulic_wet_clutch.yaml", "drivelines/dct_hydraulic.yaml",
    "drivelines/launch_shuffle.yaml"])
def test_each_signal_is_read_alone_as_every_signal_is_together(params_file):
    """signal_reader against clutch_sim.run.signals.signals(), the one definition of the
    published values, over a run's ticks: single clutch, actuator models, springs."""
    params = load_params(None if params_file is None else CONFIG / params_file,
                         {"initial.base_speed": 100.0} if params_file is None else {})
    driveline = params.driveline
    names = {} if driveline is None else {
        "shaft_names": [s.name for s in driveline.shafts],
        "clutch_names": [c.name for c in driveline.clutches],
        "spring_names": [s.name for s in driveline.springs]}
    session = Session(params)
    session.tick()
    for command, value in list(command_defaults(params).items())[:3]:
        session.receive(command, value + 50.0)
    for _ in range(30):
        tick = session.tick()
        every = signals(tick.sample, actuators=tick.actuators, **names)
        if driveline is None:
            every["base_effort"] = -tick.sample.clutch_torque_nm
            every["follower_effort"] = tick.sample.clutch_torque_nm
        for signal, value in every.items():
            read = signal_reader(params, signal)(tick)
            assert read == value and type(read) is type(value), signal


def test_a_triggered_reset_keeps_a_stuck_at_at_its_tick_armed():
    """A triggered tick applies ~/reset before its advance, at t - T: a stuck_at at t, not
    fired yet, is later than the reset and fires in that very tick (judged at t it would be
    disarmed and never fire)."""
    params = load_params(None, {"initial.base_speed": 100.0, "impairments.names": ["lock"],
                                "impairments.lock.topic": "clutch_torque",
                                "impairments.lock.field": "data",
                                "impairments.lock.stuck_at": 0.004})
    session, impairments = Session(params), StateImpairments(params)
    impairments.impair(session.tick())
    for _ in range(3):  # to 3 ms: not stuck yet
        impairments.impair(session.tick(commands_first=True))
    (chain,) = impairments.chains
    assert chain.stuck_period is None
    session.request(Event("reset"))
    tick = session.tick(commands_first=True)
    assert (tick.applied_s, tick.time_s) == (0.003, 0.004)
    impairments.impair(tick)
    assert chain.stuck_period == 4 and impairments.stuck_now == ["lock"]
