"""Scenario inputs: profiles, sine and step generators, their refusals and their limits;
the parameters file a scenario names, the inputs and events its parameters make inert, and
the bound on its duration."""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.run.commands import COMMAND_NAMES
from clutch_sim.run.scenario import (
    MAX_PUBLISH_PERIODS,
    Profile,
    ScenarioError,
    Sine,
    Step,
    check_duration,
    check_effects,
    check_inputs,
    check_limits,
    load_scenario,
    parse_scenario,
)
from support import CONFIG

SOURCE = "scenario 'x.yaml'"
DEFAULTS = {"normal_force": 0.0, "shift_force": 0.0, "drive_torque": 1.0, "load_torque": 2.0}


def scenario_with(**inputs):
    return parse_scenario({"duration": 1.0, "inputs": inputs}, SOURCE)


def refusal(**inputs) -> str:
    with pytest.raises(ScenarioError) as error:
        scenario_with(**inputs)
    return str(error.value)


def test_scenario_profile_interpolates_and_holds():
    scenario = parse_scenario({"duration": 1.0, "inputs": {
        "normal_force": [[0.1, 0.0], [0.3, 1500.0]], "drive_torque": [[0.0, 7.0]]}})
    inputs = scenario.inputs_at(0.2, DEFAULTS)
    assert list(inputs) == list(DEFAULTS)
    assert inputs["normal_force"] == pytest.approx(750.0)
    assert inputs["drive_torque"] == 7.0 and inputs["load_torque"] == 2.0
    assert inputs["shift_force"] == 0.0
    assert scenario.inputs_at(0.0, DEFAULTS)["normal_force"] == 0.0
    assert scenario.inputs_at(5.0, DEFAULTS)["normal_force"] == 1500.0
    with pytest.raises(ScenarioError):
        parse_scenario([1, 2])


def test_a_profile_is_linear_between_its_points_and_held_at_the_ends():
    profile = scenario_with(shift_force=[[1.0, 10.0], [2.0, 30.0], [4.0, -10.0]]).profiles[
        "shift_force"]
    assert isinstance(profile, Profile)
    assert [profile(t) for t in (0.0, 1.0, 1.25, 2.0, 3.0, 4.0, 9.0)] == pytest.approx(
        [10.0, 10.0, 15.0, 30.0, 10.0, -10.0, -10.0])
    assert profile.extremes() == [(1.0, 10.0), (2.0, 30.0), (4.0, -10.0)]


def test_inputs_at_keeps_the_order_of_the_defaults_and_ignores_other_signals():
    scenario = scenario_with(**{"engine/torque": [[0.0, 5.0]], "c1/normal_force": [[0.0, 3.0]]})
    defaults = {"engine/torque": 0.0, "load": 4.0}
    assert list(scenario.inputs_at(0.5, defaults).items()) == [("engine/torque", 5.0),
                                                               ("load", 4.0)]


def test_sine_follows_its_closed_form_from_its_start_time():
    sine = scenario_with(normal_force={"sine": {
        "amplitude": 200.0, "frequency": 2.0, "phase": math.pi / 6, "offset": 500.0,
        "start_time": 0.25}}).profiles["normal_force"]
    assert isinstance(sine, Sine)
    assert sine(0.0) == 500.0 and sine(0.2499) == 500.0  # the offset before the start
    assert sine(0.25) == pytest.approx(500.0 + 200.0 * 0.5)  # sin(pi/6)
    # t - t0 = 0.0625 s: 2 pi * 2 Hz * 0.0625 s = pi/4, + pi/6 = 5 pi/12.
    assert sine(0.3125) == pytest.approx(500.0 + 200.0 * (math.sqrt(6) + math.sqrt(2)) / 4)
    # t - t0 = 0.125 s: pi/2 + pi/6 = 2 pi/3.
    assert sine(0.375) == pytest.approx(500.0 + 200.0 * math.sqrt(3) / 2)
    assert sine(0.75) == pytest.approx(500.0 + 200.0 * 0.5)  # one whole period on
    assert sorted(v for _, v in sine.extremes()) == [300.0, 500.0, 700.0]


def test_sine_defaults_to_a_unit_amplitude_and_zero_everything_else():
    sine = scenario_with(drive_torque={"sine": {"frequency": 1.0}}).profiles["drive_torque"]
    assert sine == Sine(1.0, 1.0, 0.0, 0.0, 0.0)
    assert sine(0.0) == 0.0 and sine(-1.0) == 0.0
    assert sine(0.25) == pytest.approx(1.0) and sine(0.75) == pytest.approx(-1.0)
    assert scenario_with(drive_torque={"sine": None}).profiles["drive_torque"](0.3) == 0.0


def test_step_is_its_offset_before_the_start_time_and_offset_plus_height_from_it():
    step = scenario_with(load_torque={"step": {"height": -3.0, "offset": 10.0,
                                               "start_time": 0.5}}).profiles["load_torque"]
    assert isinstance(step, Step)
    assert [step(t) for t in (0.0, 0.4999, 0.5, 0.75, 100.0)] == [10.0, 10.0, 7.0, 7.0, 7.0]
    assert sorted(v for _, v in step.extremes()) == [7.0, 10.0]
    unit = scenario_with(load_torque={"step": {}}).profiles["load_torque"]
    assert unit == Step(1.0, 0.0, 0.0)
    assert unit(-0.1) == 0.0 and unit(0.0) == 1.0


def test_generators_feed_inputs_at():
    scenario = scenario_with(normal_force={"step": {"height": 100.0, "start_time": 0.5}},
                             drive_torque={"sine": {"amplitude": 2.0, "frequency": 1.0}})
    assert scenario.inputs_at(0.25, DEFAULTS) == pytest.approx(
        {"normal_force": 0.0, "shift_force": 0.0, "drive_torque": 2.0, "load_torque": 2.0})
    assert scenario.inputs_at(0.5, DEFAULTS)["normal_force"] == 100.0


@pytest.mark.parametrize(("spec", "message"), [
    ({"sine": {"amplitude": 1.0, "period": 2.0}},
     "inputs.normal_force.sine: unknown key 'period' (expected amplitude, frequency, phase, "
     "offset, start_time)"),
    ({"step": {"height": 1.0, "amplitude": 2.0}},
     "inputs.normal_force.step: unknown key 'amplitude' (expected height, offset, start_time)"),
    ({"sine": {}, "step": {}}, "inputs.normal_force: expected exactly one of sine, step, got "
                               "sine, step"),
    ({"ramp": {}}, "inputs.normal_force: expected exactly one of sine, step, got ramp"),
    ({}, "inputs.normal_force: expected exactly one of sine, step, got nothing"),
    ({"sine": [1, 2]}, "inputs.normal_force.sine: expected a mapping of settings, got [1, 2]"),
    ({"sine": {"frequency": "abc"}},
     "inputs.normal_force.sine.frequency: expected a finite number, got 'abc'"),
    ({"sine": {"amplitude": float("inf")}},
     "inputs.normal_force.sine.amplitude: expected a finite number, got inf"),
    ({"step": {"height": True}}, "inputs.normal_force.step.height: expected a finite number, "
                                 "got True"),
    ({"step": {"start_time": float("nan")}},
     "inputs.normal_force.step.start_time: expected a finite number, got nan"),
    ({"sine": {"frequency": -1.0}}, "inputs.normal_force.sine.frequency: must be at least 0, "
                                    "got -1"),
    ([], "inputs.normal_force: expected a non-empty list of [time, value] points, "
         "{sine: {...}} or {step: {...}}"),
    ("fast", "inputs.normal_force: expected a non-empty list of [time, value] points, "
             "{sine: {...}} or {step: {...}}"),
])
def test_a_malformed_generator_is_refused_naming_the_file_and_the_key(spec, message):
    assert refusal(normal_force=spec) == f"{SOURCE}: {message}"


@pytest.mark.parametrize("name", ["", 3, None])
def test_an_input_name_must_be_a_non_empty_string(name):
    with pytest.raises(ScenarioError, match=r"scenario 'x.yaml': inputs: an input name must "
                                            r"be a non-empty string"):
        parse_scenario({"duration": 1.0, "inputs": {name: [[0.0, 1.0]]}}, SOURCE)


def test_names_are_not_checked_by_the_parse_but_by_check_inputs():
    scenario = scenario_with(normal_force=[[0.0, 1.0]], torque=[[0.0, 1.0]])
    with pytest.raises(ScenarioError) as error:
        check_inputs(scenario, COMMAND_NAMES)
    assert str(error.value) == (f"{SOURCE}: inputs.torque: not one of normal_force, "
                                "shift_force, drive_torque, load_torque")
    check_inputs(scenario, ("normal_force", "torque"))
    check_inputs(scenario_with(**{"c1/normal_force": [[0.0, 1.0]]}), ["c1/normal_force"])


def limit_refusal(**inputs) -> str:
    scenario = scenario_with(**inputs)
    check_inputs(scenario, COMMAND_NAMES)
    with pytest.raises(ScenarioError) as error:
        check_limits(scenario, validate({}))
    return str(error.value)


def test_check_limits_refuses_a_profile_point_naming_its_time():
    assert limit_refusal(drive_torque=[[0.0, 0.0], [0.5, -2e6]]) == (
        f"{SOURCE}: inputs.drive_torque at t = 0.5 s: -2e+06 is beyond limits.max_torque "
        "(1e+06 N m)")


def test_check_limits_refuses_a_sine_whose_crest_is_beyond_the_limit():
    params = validate({})
    assert params["limits.max_force"] == 1e6
    within = scenario_with(normal_force={"sine": {"amplitude": 1e5, "offset": 9e5}})
    check_inputs(within, COMMAND_NAMES)
    check_limits(within, params)  # the crest is exactly at the limit
    assert limit_refusal(normal_force={"sine": {"amplitude": 2e5, "offset": 9e5}}) == (
        f"{SOURCE}: inputs.normal_force (sine) reaches 1.1e+06, which is beyond "
        "limits.max_force (1e+06 N)")
    # A negative amplitude reaches the same crests.
    assert "(sine) reaches -1.1e+06" in limit_refusal(
        shift_force={"sine": {"amplitude": -2e5, "offset": -9e5, "start_time": 5.0}})


def test_check_limits_refuses_a_step_whose_top_is_beyond_the_limit():
    assert limit_refusal(shift_force={"step": {"height": 2e5, "offset": 9e5}}) == (
        f"{SOURCE}: inputs.shift_force (step) reaches 1.1e+06, which is beyond "
        "limits.max_force (1e+06 N)")
    assert "(step) reaches 2e+06" in limit_refusal(load_torque={"step": {"offset": 2e6,
                                                                         "height": -2e6}})


def test_check_limits_refuses_a_generator_that_overflows():
    assert limit_refusal(normal_force={"sine": {"amplitude": 1e308, "offset": 1e308}}) == (
        f"{SOURCE}: inputs.normal_force (sine) reaches inf, which is not finite")


def test_check_limits_accepts_every_signal_within_the_limits():
    scenario = scenario_with(normal_force=[[0.0, 0.0], [1.0, 1e6]],
                             shift_force={"sine": {"amplitude": 5e5, "offset": -5e5}},
                             drive_torque={"step": {"height": -1e6}})
    check_inputs(scenario, COMMAND_NAMES)
    check_limits(scenario, validate({}))


def test_check_limits_refuses_an_input_it_has_no_limit_for():
    with pytest.raises(ScenarioError, match=r"inputs\.torque: not one of normal_force"):
        check_limits(scenario_with(torque={"step": {}}), validate({}))


def test_params_is_relative_to_the_scenario_file_and_must_exist(tmp_path):
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "faults.yaml").write_text("/**:\n  ros__parameters: {}\n")
    path = tmp_path / "scenarios" / "s.yaml"
    path.write_text("params: ../faults.yaml\nduration: 1.0\n")
    assert load_scenario(path).params_path.resolve() == tmp_path / "faults.yaml"
    assert load_scenario(CONFIG / "scenarios" / "engagement.yaml").params_path is None
    path.write_text("params: ../nope.yaml\nduration: 1.0\n")
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    assert str(error.value) == (f"scenario '{path}': params: no file "
                                f"{tmp_path / 'scenarios' / '..' / 'nope.yaml'}")


@pytest.mark.parametrize("params", ["", 3, ["a.yaml"]])
def test_params_must_be_a_path(params):
    with pytest.raises(ScenarioError, match=r"^scenario 'x.yaml': params: expected the path "
                                            r"of a parameters file, got "):
        parse_scenario({"duration": 1.0, "params": params}, SOURCE)


def effect_refusal(params, **scenario) -> str:
    with pytest.raises(ScenarioError) as error:
        check_effects(parse_scenario({"duration": 1.0, **scenario}, SOURCE), params)
    return str(error.value)


def test_a_force_command_the_shift_linkage_mode_ignores_is_refused_by_name():
    physical = validate({})
    conserving = validate({"geometry.shift_linkage_control": "conserving_port"})
    assert effect_refusal(physical, inputs={"shift_force": [[0.1, 5.0]]}) == (
        f"{SOURCE}: inputs.shift_force has no effect: geometry.shift_linkage_control is "
        "'physical_signal' (set it to 'conserving_port', e.g. with config/conserving_port.yaml)")
    assert effect_refusal(conserving, inputs={"normal_force": {"step": {}}}) == (
        f"{SOURCE}: inputs.normal_force has no effect: geometry.shift_linkage_control is "
        "'conserving_port': shift_force drives the linkage and the ring stop makes the normal "
        "force")
    both_torques = {"drive_torque": [[0.0, 1.0]], "load_torque": [[0.0, 1.0]]}
    check_effects(scenario_with(normal_force=[[0.0, 1.0]], **both_torques), physical)
    check_effects(scenario_with(shift_force=[[0.0, 1.0]], **both_torques), conserving)


def test_fault_events_without_a_modelled_fault_are_refused_naming_the_event():
    events = [{"time": 0.2, "action": "reset"}, {"time": 0.5, "action": "trigger_fault"}]
    assert effect_refusal(validate({}), events=events) == (
        f"{SOURCE}: events[1] (trigger_fault at 0.5 s) has no effect: faults.enabled is false "
        "(set it to true, e.g. with config/faults_enabled.yaml)")
    assert "events[0] (reset_fault at 0.1 s) has no effect" in effect_refusal(
        validate({}), events=[{"time": 0.1, "action": "reset_fault"}])
    check_effects(parse_scenario({"duration": 1.0, "events": events}),
                  validate({"faults.enabled": True}))
    check_effects(parse_scenario({"duration": 1.0, "events": events[:1]}), validate({}))


def two_clutch_driveline(**values):
    return validate({"driveline.shafts": ["engine", "odd", "even"],
                     "driveline.clutches": ["c1", "c2"], "shafts.engine.inertia": 0.2,
                     "shafts.odd.inertia": 0.02, "shafts.even.inertia": 0.02,
                     "clutches.c1.base": "engine", "clutches.c1.follower": "odd",
                     "clutches.c2.base": "engine", "clutches.c2.follower": "even", **values})


def test_a_driveline_clutch_is_checked_by_its_own_parameters():
    params = two_clutch_driveline(**{
        "clutches.c2.geometry.shift_linkage_control": "conserving_port"})
    check_effects(scenario_with(**{"c1/normal_force": [[0.0, 1.0]],
                                   "c2/shift_force": [[0.0, 1.0]]}), params)
    assert effect_refusal(params, inputs={"c1/shift_force": [[0.0, 1.0]]}) == (
        f"{SOURCE}: inputs.c1/shift_force has no effect: "
        "clutches.c1.geometry.shift_linkage_control is 'physical_signal' (set it to "
        "'conserving_port')")
    assert "inputs.c2/normal_force has no effect: clutches.c2.geometry.shift_linkage_control " \
           "is 'conserving_port': c2/shift_force drives" in effect_refusal(
               params, inputs={"c2/normal_force": [[0.0, 1.0]]})
    trigger = [{"time": 0.0, "action": "trigger_fault"}]
    assert effect_refusal(params, events=trigger).endswith(
        "has no effect: faults.enabled is false for every clutch "
        "(clutches.c1.faults.enabled, clutches.c2.faults.enabled)")
    check_effects(parse_scenario({"duration": 1.0, "events": trigger}),
                  two_clutch_driveline(**{"clutches.c2.faults.enabled": True}))


def test_a_run_of_more_publish_periods_than_the_bound_is_refused():
    at_bound = parse_scenario({"duration": MAX_PUBLISH_PERIODS / 1000.0}, SOURCE)
    check_duration(at_bound, 1000.0)
    with pytest.raises(ScenarioError) as error:
        check_duration(at_bound, 1001.0)
    assert str(error.value) == (
        f"{SOURCE}: duration 10000 s is 1.001e+07 publish periods at 1001 Hz, more than the "
        "1e+07 a run may have (at most 9990.01 s at this rate)")
    with pytest.raises(ScenarioError, match=r"duration 1e\+12 s is 1e\+15 publish periods"):
        check_duration(parse_scenario({"duration": 1e12}, SOURCE), 1000.0)
