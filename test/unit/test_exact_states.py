"""The exact states of an impaired run rebuilt from what it published
(clutch_sim.analysis.exact_states; docs/recording_and_review.md, Impaired runs)."""

import numpy as np

from clutch_sim.analysis.exact_states import ExactStates, PublishedStates, published_field
from clutch_sim.analysis.recorded_run import recorded_topic_names
from clutch_sim.config.parameters import validate
from clutch_sim.run.session import Event

PERIOD_NS = 1_000_000


def params_with(**impairments):
    values = {"impairments.names": list(impairments)}
    for name, settings in impairments.items():
        values.update({f"impairments.{name}.{key}": value for key, value in settings.items()})
    return validate(values)


def names(params):
    return recorded_topic_names("/clutch", "clutch_sim", params)


def published(**columns):
    present = {role: ~np.isnan(values) for role, values in columns.items()}
    return PublishedStates(present, {role: {"data": values} for role, values in columns.items()},
                           {}, {}, {})


def test_a_delayed_topic_is_shifted_back_unknown_past_a_reset_or_between_ticks():
    # power delayed 2 periods; ticks of one and of two periods, a reset applied at tick 5.
    params = params_with(power_link={"topic": "power", "delay": 0.002})
    exact = ExactStates(params, names(params), set(), PERIOD_NS)
    ticks = np.array([0, 1, 2, 3, 5, 6, 7]) * PERIOD_NS
    power = np.array([10.0, 11.0, 12.0, 13.0, 15.0, 16.0, 17.0])  # as logged at the ticks
    exact.add("block", ticks, published(power=power), {"power": (ticks, {"data": power})},
              {4: [Event("reset")]})
    [(token, columns, complete)] = list(exact.ready(final=True))
    # Tick t holds what was logged at t + 2 periods: none at 4 or 8 or 9; the reset at 5
    # refilled the queue, so what 5 logs is not tick 3's sample.
    expected = np.array([12.0, 13.0, np.nan, np.nan, 17.0, np.nan, np.nan])
    assert token == "block"
    np.testing.assert_array_equal(columns["power"]["data"], expected)
    np.testing.assert_array_equal(complete, ~np.isnan(expected))


def test_a_block_waits_for_the_messages_of_its_last_ticks():
    params = params_with(power_link={"topic": "power", "delay": 0.002})
    exact = ExactStates(params, names(params), set(), PERIOD_NS)
    first, second = np.arange(0, 4) * PERIOD_NS, np.arange(4, 8) * PERIOD_NS
    values = np.arange(8.0)
    exact.add(1, first, published(power=values[:4]), {"power": (first, {"data": values[:4]})},
              {})
    assert list(exact.ready()) == []  # ticks 2 and 3 need the next batch
    exact.add(2, second, published(power=values[4:]),
              {"power": (second, {"data": values[4:]})}, {})
    [(token, columns, complete)] = list(exact.ready())
    assert token == 1 and complete.all()
    np.testing.assert_array_equal(columns["power"]["data"], values[2:6])
    [(token, columns, complete)] = list(exact.ready(final=True))
    np.testing.assert_array_equal(complete, [True, True, False, False])  # the run's end


def test_an_impaired_field_is_its_truth_and_a_dropped_period_unknown():
    params = params_with(
        torque_estimate={"topic": "clutch_torque", "field": "data", "noise_std": 1.0},
        power_link={"topic": "power", "drop_rate": 0.5})
    exact = ExactStates(params, names(params), set(), PERIOD_NS)
    ticks = np.arange(3) * PERIOD_NS
    states = published(clutch_torque=np.array([5.5, 6.5, 7.5]),
                       power=np.array([1.0, np.nan, 3.0]))  # dropped at tick 1
    states.truth["torque_estimate"] = np.array([5.0, 6.0, 7.0])
    exact.add(0, ticks, states, {}, {})
    [(_, columns, complete)] = list(exact.ready())
    np.testing.assert_array_equal(columns["clutch_torque"]["data"], [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(complete, [True, False, True])


def test_each_signal_is_published_by_its_topic_and_column():
    single = validate({})
    assert published_field(single, "base_speed") == ("joint_states", "velocity.base_shaft")
    assert published_field(single, "follower_effort") == ("joint_states",
                                                          "effort.follower_shaft")
    assert published_field(single, "temperature_c") == ("temperature", "temperature")
    assert published_field(single, "applied_normal_force") == ("applied_normal_force", "data")
