"""The clutch_plant fixture on an impaired node (issue 25): it pairs each period's messages
across drops and delays by `~/impairments/dropped`, shows a dropped topic's values as the
last ones received, and gives each impaired field's exact value in `state.truth`, float for
float what the headless run (clutch_sim.run.impairment_run, itself tested against the
effects' definitions) publishes; a triggered run with the shipped impairments repeats
itself bit for bit."""

import itertools
import sys

import pytest

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.config.impairments import PUBLISH_TRUTH
from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import run_scenario
from clutch_sim.run.impairment_run import StateImpairments, as_received
from clutch_sim.run.impairment_streams import ImpairmentStream
from clutch_sim.run.impairment_topics import JOINT_STATES
from clutch_sim.run.plant_state import PlantStateBuilder
from clutch_sim.run.recording_names import impairment_roles
from clutch_sim.run.scenario import parse_scenario
from clutch_sim.sim_time import to_ns
from support import ROOT

PERIOD_S = 1e-3
FORCE_N = 1500.0  # published before the first step: applied from period 1 on
SINGLE_STEPS, BATCHED_STEPS = 12, 40  # stepped one by one, then in ~/step calls of 10
SPEED_SENSOR = {"topic": "joint_states", "field": "velocity", "joint": "base_shaft",
                "bias": 0.2, "noise_std": 0.5, "seed": 1}
CASES = {
    # Drops on a Float64 (no stamp) and on joint_states itself (lockstep allows it).
    "drops": {"speed_sensor": SPEED_SENSOR,
              "slip_link": {"topic": "slip", "drop_rate": 0.3, "seed": 5},
              "joint_link": {"topic": "joint_states", "drop_rate": 0.2, "seed": 6}},
    # joint_states 3 periods late (its stamp with it), drops on the stamped Temperature, a
    # held torque estimate.
    "delays": {"speed_sensor": SPEED_SENSOR,
               "joint_link": {"topic": "joint_states", "delay": 0.003, "seed": 7},
               "oil_temperature": {"topic": "temperature", "field": "temperature",
                                   "noise_std": 0.5, "drop_rate": 0.3, "seed": 8},
               "torque_estimate": {"topic": "clutch_torque", "field": "data",
                                   "hold_periods": 4, "seed": 9}},
}


def overrides(impairments: dict) -> dict:
    values = {"initial.base_speed": 200.0, "impairments.names": list(impairments)}
    for name, settings in impairments.items():
        values.update({f"impairments.{name}.{key}": value for key, value in settings.items()})
    return values


def headless(params, periods: int):
    """Per tick of the lockstep run (t = 0 first): the state as received, as the headless
    controller loop makes it, and the topics dropped."""
    impairments, builder, ticks = StateImpairments(params), PlantStateBuilder(params), []

    def observe(tick) -> None:
        published = impairments.period(tick)
        dropped = frozenset(impairments.dropped_topics)
        ticks.append((as_received(builder.state(tick), published, impairments.truth(published),
                                  impairments.stamps_ns.get(JOINT_STATES), dropped), dropped))

    scenario = {"duration": periods * PERIOD_S, "initial": {"base_speed": 200.0},
                "inputs": {"normal_force": [[0.0, 0.0], [PERIOD_S, FORCE_N],
                                            [periods * PERIOD_S, FORCE_N]]}}
    run_scenario(params, parse_scenario(scenario), observe)
    return ticks


@pytest.mark.parametrize("case", CASES)
def test_lockstep_periods_pair_across_drops_and_delays_as_the_headless_run(clutch_plant, case):
    values = overrides(CASES[case])
    periods = SINGLE_STEPS + BATCHED_STEPS
    expected = headless(load_params(None, values), periods)[1:]  # the node publishes no t = 0
    dropped = [topics for _, topics in expected]
    droppers = {"drops": ("slip", "joint_states"), "delays": ("temperature",)}[case]
    # The drops show on every dropping topic, in some periods only, never in the first
    # (nothing received before it: the kit would have no value to show).
    for topic in droppers:
        assert 5 <= sum(topic in topics for topics in dropped) <= periods - 5, topic
    assert not dropped[0]
    states = [state for state, _ in expected]
    # What drops changes every period (the clutch slips, heats up): a misplaced message
    # shows.
    exact = headless(load_params(None, overrides({})), periods)[1:]
    for signal in ([state.slip_rad_s for state, _ in exact],
                   [state.temperature_k for state, _ in exact],
                   [state.base_speed_rad_s for state, _ in exact]):
        assert len(set(signal)) == periods

    plant = clutch_plant(overrides=values)
    plant.publish("normal_force", FORCE_N)
    for k in range(SINGLE_STEPS):  # each period as received, with its truth
        state = plant.step()
        assert state == expected[k][0], k + 1
        assert state.dropped == expected[k][1]  # missing on those topics only
        assert set(state.truth) == {name for name, item in CASES[case].items() if "field" in item}
    plant.step(BATCHED_STEPS, every_period=True)
    # Every period paired: one row each, none missed, each the headless one, in order.
    history = plant.history()
    assert len(history) == periods and history.missed_periods == 0
    assert list(history.time_s) == [state.time_s for state in states]
    assert list(history.base_speed_rad_s) == [state.base_speed_rad_s for state in states]
    assert list(history.slip_rad_s) == [state.slip_rad_s for state in states]
    assert list(history.clutch_torque_nm) == [state.clutch_torque_nm for state in states]
    assert list(history.temperature_k) == [state.temperature_k for state in states]
    assert plant.state == states[-1]
    # ~/impairments/dropped named exactly the headless run's drops, by the period's stamp.
    assert plant.dropped_topics() == {to_ns((k + 1) * PERIOD_S): topics
                                      for k, topics in enumerate(dropped)}
    if case == "delays":  # joint_states' stamp is its sample's: 3 periods late, the first
        assert [state.stamp_ns for state in states[:5]] == [0, 0, 0, 1_000_000, 2_000_000]


def test_a_drop_rate_set_live_on_a_link_is_paired_from_the_next_period(clutch_plant):
    """Two delayed topics drop once a drop_rate is set live: from the next period each
    sample whose uniform is below it leaves its slot empty, published its delay later, and
    the kit pairs every period across those drops."""
    links = {"torque_link": {"topic": "clutch_torque", "delay": 0.002, "seed": 5},
             "slip_link": {"topic": "slip", "delay": 0.001, "seed": 6}}
    plant = clutch_plant(overrides=overrides(links))
    plant.publish("normal_force", FORCE_N)
    before, after = 5, 40
    for _ in range(before):
        plant.step()
    plant.set_parameters({"impairments.torque_link.drop_rate": 0.5,
                          "impairments.slip_link.drop_rate": 0.5})
    states = [plant.step() for _ in range(after)]
    streams = {name: ImpairmentStream(seed, name) for name, seed in (("torque_link", 5),
                                                                   ("slip_link", 6))}
    live = before + 1  # the first period with the new drop_rate

    def drops(name: str, delay: int, k: int) -> bool:
        return k - delay >= live and streams[name].uniform(k - delay) < 0.5
    periods = range(1, before + after + 1)
    expected = {to_ns(k * PERIOD_S): frozenset(
        {*(("slip",) if drops("slip_link", 1, k) else ()),
         *(("clutch_torque",) if drops("torque_link", 2, k) else ())}) for k in periods}
    assert plant.dropped_topics() == expected
    assert all(5 <= sum(topic in topics for topics in expected.values()) <= 30
               for topic in ("slip", "clutch_torque"))
    history = plant.history()
    assert len(history) == len(periods) and history.missed_periods == 0
    assert [state.dropped for state in states] == list(expected.values())[before:]
    for previous, state in itertools.pairwise(states):  # a dropped value: the last received
        if "slip" in state.dropped:
            assert state.slip_rad_s == previous.slip_rad_s


def test_a_lone_publish_truth_changes_nothing():
    """The fixture sets impairments.publish_truth on every node: without impairments it
    adds no topic and no impairment."""
    plain, with_truth = load_params(None, {}), load_params(None, {PUBLISH_TRUTH: True})
    assert with_truth[PUBLISH_TRUTH] and not with_truth.impairments
    assert impairment_roles(with_truth) == impairment_roles(plain) == ()


def _triggered_run(clutch_plant):
    """What the fixture receives of a triggered run of the example controller with the
    shipped impairments, and the commands its bag applied."""
    plant = clutch_plant(ROOT / "config/impairments/realistic_sensors.yaml",
                         overrides={"initial.base_speed": 200.0}, mode="triggered",
                         controller=[sys.executable, "-m", "msg_adapters.engagement_controller",
                                     "--ros-args", "-r", "__ns:=/clutch", "-p",
                                     "feedforward_lead_s:=0.0005"], timeout_s=60.0)
    received = {}

    def keep(state) -> bool:
        received[state.stamp_ns] = state
        return state.time_s >= 0.2

    plant.wait_for(keep, timeout_s=60.0)
    plant.stop()
    ticks = load_run(plant.bag).ticks
    return received, [(tick.time_ns, name, value) for tick in ticks
                      for name, value in tick.commands if tick.time_ns <= 200_000_000]


def test_a_triggered_run_with_the_shipped_impairments_repeats_bit_for_bit(clutch_plant):
    first, first_commands = _triggered_run(clutch_plant)
    second, second_commands = _triggered_run(clutch_plant)
    common = first.keys() & second.keys()
    assert len(common) >= 100  # of 200 periods: a loaded machine may drop a few, not most
    assert all(first[stamp] == second[stamp] for stamp in common)
    assert all(len(first[stamp].truth) == 3 for stamp in common)
    assert first_commands == second_commands and len(first_commands) > 100


def test_a_realtime_plant_whose_states_drop_is_refused_by_name(clutch_plant):
    """A realtime node publishes before the fixture's readers match: the periods of a
    dropping topic could not be placed."""
    with pytest.raises(ValueError, match=r"mode 'realtime': slip drop messages .* lockstep or "
                                         r"triggered mode only"):
        clutch_plant(overrides=overrides({"slip_link": CASES["drops"]["slip_link"]}),
                     mode="realtime")


def test_a_first_period_that_drops_joint_states_says_so_and_the_next_shows_a_state(
        clutch_plant):
    def draws(seed: int) -> list[float]:
        stream = ImpairmentStream(seed, "joint_link")
        return [stream.uniform(k) for k in range(3)]
    # Period 0 (t = 0, not published in lockstep) any, period 1 dropped, period 2 not.
    seed = next(seed for seed in range(1000) if draws(seed)[1] < 0.2 <= draws(seed)[2])
    plant = clutch_plant(overrides=overrides(
        {"joint_link": {"topic": "joint_states", "drop_rate": 0.2, "seed": seed}}))
    with pytest.raises(LookupError, match="the first periods dropped joint_states before any "
                                          "message of it arrived"):
        plant.step()
    state = plant.step()
    assert state.time_s == 2 * PERIOD_S and state.dropped == frozenset()
