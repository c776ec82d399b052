"""The exact states of an impaired run rebuilt from what it published
(clutch_sim.analysis.exact_states; docs/recording_and_review.md, Impaired runs)."""

import numpy as np

from clutch_sim.analysis.exact_states import ExactStates, PublishedStates, published_field
from clutch_sim.analysis.recorded_run import recorded_topic_names
from clutch_sim.config.parameters import validate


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


def copy(values: np.ndarray, column: str = "data") -> tuple[np.ndarray, dict]:
    """An exact copy's topic at the ticks, as recorded_run reads it (NaN: no message)."""
    return ~np.isnan(values), {column: values}


def test_a_delayed_or_dropping_topic_is_its_exact_copy():
    # power delayed and dropping: at tick 1 none published, at the others an older sample.
    params = params_with(power_link={"topic": "power", "delay": 0.002, "drop_rate": 0.5})
    exact = ExactStates(params, names(params), set())
    assert exact.copies == {"/clutch/clutch_sim/truth/states/power": "power"}
    states = published(power=np.array([10.0, np.nan, 10.0, 11.0]))
    columns, complete = exact.exact(states, {"power": copy(np.array([10.0, 11.0, 12.0,
                                                                     13.0]))}, 4)
    np.testing.assert_array_equal(columns["power"]["data"], [10.0, 11.0, 12.0, 13.0])
    assert complete.all()


def test_without_its_exact_copy_a_linked_topic_is_unknown():
    # A bag cut short, or an older one: published values are not taken for exact ones.
    params = params_with(power_link={"topic": "power", "delay": 0.002})
    exact = ExactStates(params, names(params), set())
    columns, complete = exact.exact(published(power=np.array([10.0, 10.0, 10.0])),
                                    {"power": copy(np.array([10.0, 11.0, np.nan]))}, 3)
    np.testing.assert_array_equal(complete, [True, True, False])
    columns, complete = exact.exact(published(power=np.array([10.0, 10.0])), {}, 2)
    assert not complete.any() and columns["power"] == {}


def test_an_impaired_field_is_its_truth_and_a_linked_one_its_copy():
    params = params_with(
        torque_estimate={"topic": "clutch_torque", "field": "data", "noise_std": 1.0},
        slip_sensor={"topic": "slip", "field": "data", "bias": 1.0},
        slip_link={"topic": "slip", "drop_rate": 0.5})
    exact = ExactStates(params, names(params), set())
    states = published(clutch_torque=np.array([5.5, 6.5, 7.5]),
                       slip=np.array([2.0, np.nan, 4.0]))  # biased, dropped at tick 1
    states.truth.update(torque_estimate=np.array([5.0, 6.0, 7.0]),
                        slip_sensor=np.array([1.0, 2.0, 3.0]))
    columns, complete = exact.exact(states, {"slip": copy(np.array([1.0, 2.0, 3.0]))}, 3)
    np.testing.assert_array_equal(columns["clutch_torque"]["data"], [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(columns["slip"]["data"], [1.0, 2.0, 3.0])
    assert complete.all()
    # A JointState field's truth with the message's other fields: known where both are.
    params = params_with(speed_sensor={"topic": "joint_states", "field": "velocity",
                                       "joint": "base_shaft", "noise_std": 1.0})
    states = PublishedStates({"joint_states": np.array([True, True])},
                             {"joint_states": {"velocity.base_shaft": np.array([1.5, 2.5]),
                                               "position.base_shaft": np.array([0.1, 0.2])}},
                             {}, {"speed_sensor": np.array([1.0, np.nan])}, {})
    columns, complete = ExactStates(params, names(params), set()).exact(states, {}, 2)
    np.testing.assert_array_equal(columns["joint_states"]["velocity.base_shaft"], [1.0, np.nan])
    np.testing.assert_array_equal(columns["joint_states"]["position.base_shaft"], [0.1, 0.2])
    np.testing.assert_array_equal(complete, [True, False])


def test_each_signal_is_published_by_its_topic_and_column():
    single = validate({})
    assert published_field(single, "base_speed") == ("joint_states", "velocity.base_shaft")
    assert published_field(single, "follower_effort") == ("joint_states",
                                                          "effort.follower_shaft")
    assert published_field(single, "temperature_c") == ("temperature", "temperature")
    assert published_field(single, "applied_normal_force") == ("applied_normal_force", "data")
