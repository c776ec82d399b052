"""The `impairments:` section (issue 25): parsed into Impairments, every value checked and
every refusal naming its parameter; then checked against the plant's topics, fields and
joints (clutch_sim.run.impairment_topics)."""

import pytest
import yaml

from clutch_sim.config.impairments import Impairment, Impairments
from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.config.params_file import load_params
from clutch_sim.run.headless import scenario_params
from clutch_sim.run.impairment_topics import check_impairments, impairable_topics
from clutch_sim.run.scenario import parse_scenario
from support import CONFIG

# The issue's example, as a parameters file holds it.
EXAMPLE_TEXT = """\
/**:
  ros__parameters:
    impairments:
      names: [speed_sensor, torque_estimate, force_link]
      speed_sensor:    {topic: joint_states, field: velocity, joint: base_shaft, bias: 0.2,
                        noise_std: 0.5, quantization: 0.10471975511965977, seed: 1}
      torque_estimate: {topic: clutch_torque, field: data, hold_periods: 10, delay: 0.005,
                        seed: 2}
      force_link:      {topic: normal_force, delay: 0.002, drop_rate: 0.001, seed: 3}
      publish_truth: false
"""
EXAMPLE = {
    "impairments.names": ["speed_sensor", "torque_estimate", "force_link"],
    "impairments.speed_sensor.topic": "joint_states",
    "impairments.speed_sensor.field": "velocity",
    "impairments.speed_sensor.joint": "base_shaft",
    "impairments.speed_sensor.bias": 0.2,
    "impairments.speed_sensor.noise_std": 0.5,
    "impairments.speed_sensor.quantization": 0.10471975511965977,
    "impairments.speed_sensor.seed": 1,
    "impairments.torque_estimate.topic": "clutch_torque",
    "impairments.torque_estimate.field": "data",
    "impairments.torque_estimate.hold_periods": 10,
    "impairments.torque_estimate.delay": 0.005,
    "impairments.torque_estimate.seed": 2,
    "impairments.force_link.topic": "normal_force",
    "impairments.force_link.delay": 0.002,
    "impairments.force_link.drop_rate": 0.001,
    "impairments.force_link.seed": 3,
    "impairments.publish_truth": False,
}
SPEED = "impairments.speed_sensor"
TORQUE = "impairments.torque_estimate"
LINK = "impairments.force_link"
HYDRAULIC = CONFIG / "actuators/hydraulic_wet_clutch.yaml"
DCT = CONFIG / "drivelines/dct.yaml"
SHUFFLE = CONFIG / "drivelines/launch_shuffle.yaml"


def only(name: str, **fields: object) -> dict[str, object]:
    """One impairment `name` with `fields`."""
    return {"impairments.names": [name],
            **{f"impairments.{name}.{key}": value for key, value in fields.items()}}


def changed(**changes: object) -> dict[str, object]:
    """The example with dotted changes (keyword `speed_sensor__bias` is
    `impairments.speed_sensor.bias`); a value of None removes the name."""
    values = dict(EXAMPLE)
    for key, value in changes.items():
        name = "impairments." + key.replace("__", ".")
        if value is None:
            values.pop(name)
        else:
            values[name] = value
    return values


def refusal(values: dict[str, object]) -> ParameterError:
    with pytest.raises(ParameterError) as caught:
        validate(values)
    return caught.value


def plant_refusal(values: dict[str, object], path=None) -> ParameterError:
    params = load_params(path, values)  # the configuration layer accepts it
    with pytest.raises(ParameterError) as caught:
        check_impairments(params)
    return caught.value


# Accepted configurations.

def test_the_issue_example_parses_into_its_impairments(tmp_path):
    path = tmp_path / "impaired.yaml"
    path.write_text(EXAMPLE_TEXT)
    params = load_params(path)
    assert params.impairments == Impairments((
        Impairment("speed_sensor", "joint_states", "velocity", "base_shaft", bias=0.2,
                   noise_std=0.5, quantization=0.10471975511965977, seed=1),
        # 0.005 s and 0.002 s at the default sim.publish_rate of 1 kHz
        Impairment("torque_estimate", "clutch_torque", "data", hold_periods=10,
                   delay_periods=5, seed=2),
        Impairment("force_link", "normal_force", delay_periods=2, drop_rate=0.001, seed=3),
    ), publish_truth=False)
    assert params.impairments.items[0].has_value_effects
    assert not params.impairments.items[0].has_message_effects
    assert not params.impairments.items[2].has_value_effects
    check_impairments(params)  # every topic, field and joint is the plant's


def test_impairments_keep_the_names_order_and_publish_truth():
    params = validate({**changed(names=["force_link", "speed_sensor", "torque_estimate"]),
                       "impairments.publish_truth": True})
    assert [i.name for i in params.impairments.items] == ["force_link", "speed_sensor",
                                                          "torque_estimate"]
    assert params.impairments.publish_truth


@pytest.mark.parametrize(("rate_hz", "periods"), [(1000.0, 5), (200.0, 1), (4000.0, 20)])
def test_a_delay_counts_whole_publish_periods(rate_hz, periods):
    values = {**only("late", topic="slip", delay=0.005), "sim.publish_rate": rate_hz,
              "sim.step_rate": 8000.0}
    assert validate(values).impairments.items[0].delay_periods == periods


def test_a_delay_off_the_publish_periods_is_refused_saying_the_period():
    error = refusal({**only("late", topic="slip", delay=0.005), "sim.publish_rate": 500.0})
    assert error.name == "impairments.late.delay"
    assert "(0.002 s at sim.publish_rate 500 Hz); it is 2.5" in error.rule


def test_values_left_out_have_no_effect():
    impairment = validate(only("link", topic="normal_force", drop_rate=0.5)).impairments.items[0]
    assert impairment == Impairment("link", "normal_force", drop_rate=0.5)
    assert (impairment.field, impairment.joint, impairment.bias, impairment.noise_std,
            impairment.quantization, impairment.hold_periods, impairment.stuck_at_s,
            impairment.delay_periods, impairment.seed) == ("", "", 0.0, 0.0, 0.0, 1, None, 0, 0)


def test_stuck_at_and_a_bool_topic_take_a_field_with_stuck_at_only():
    params = validate(only("stuck", topic="locked", field="data", stuck_at=0.25, seed=7))
    assert params.impairments.items[0].stuck_at_s == 0.25
    check_impairments(params)


def test_integers_are_accepted_for_real_values():
    impairment = validate(only("s", topic="slip", field="data", bias=1, stuck_at=2,
                               delay=0)).impairments.items[0]
    assert (impairment.bias, impairment.stuck_at_s, impairment.delay_periods) == (1.0, 2.0, 0)
    assert isinstance(impairment.bias, float)


def test_without_impairments_the_parameter_set_is_unchanged():
    path = CONFIG / "cone_clutch.yaml"
    params = load_params(path)
    assert params.impairments == Impairments()
    assert not params.impairments
    assert not any(name.startswith("impairments") for name in params)
    assert not any(name.startswith("impairments") for name in params.to_dict())
    impaired = load_params(path, EXAMPLE)
    # The impairments add their own values and change nothing else.
    assert {k: v for k, v in impaired.items() if not k.startswith("impairments.")} == dict(params)
    assert {k: v for k, v in impaired.items() if k.startswith("impairments.")} == EXAMPLE


def test_an_empty_names_list_gives_no_impairments():
    params = validate({"impairments.names": [], "impairments.publish_truth": True})
    assert not params.impairments and params.impairments.publish_truth


def test_a_driveline_takes_impairments_on_its_own_topics():
    values = {"impairments.names": ["speed", "torque", "link"],
              "impairments.speed.topic": "joint_states", "impairments.speed.field": "velocity",
              "impairments.speed.joint": "output", "impairments.speed.noise_std": 0.1,
              "impairments.torque.topic": "c1/clutch_torque", "impairments.torque.field": "data",
              "impairments.torque.hold_periods": 4,
              "impairments.link.topic": "c2/normal_force", "impairments.link.delay": 0.001}
    params = load_params(DCT, values)
    assert params.driveline is not None
    assert [i.topic for i in params.impairments.items] == ["joint_states", "c1/clutch_torque",
                                                           "c2/normal_force"]
    check_impairments(params)


def test_the_parameters_round_trip_through_to_dict():
    params = validate(EXAMPLE)
    assert validate(params.to_dict()).impairments == params.impairments


# Live changes.

def test_a_live_change_of_noise_std_is_accepted():
    params = validate(EXAMPLE)
    after = params.replace({f"{SPEED}.noise_std": 0.25})
    assert after.impairments.items[0].noise_std == 0.25
    assert after.impairments.items[1:] == params.impairments.items[1:]


def test_a_live_change_of_a_delay_by_less_than_the_tolerance_is_no_change():
    params = validate(EXAMPLE)
    after = params.replace({f"{TORQUE}.delay": 0.005 * (1 + 1e-12)})
    assert after.impairments.items[1].delay_periods == 5


@pytest.mark.parametrize(("name", "value", "was"), [
    (f"{SPEED}.seed", 4, "it is 1"),
    (f"{TORQUE}.delay", 0.006, "it is 5 publish periods"),
    (f"{SPEED}.delay", 0.001, "it is 0 publish periods"),  # a delay where there was none
])
def test_a_live_change_of_seed_or_delay_is_refused(name, value, was):
    with pytest.raises(ParameterError) as caught:
        validate(EXAMPLE).replace({name: value})
    assert caught.value.name == name and caught.value.value == value
    assert "is fixed at start" in caught.value.rule and was in caught.value.rule


# Refusals by the configuration layer, each by the parameter it names.

@pytest.mark.parametrize(("values", "name", "says"), [
    (changed(names="speed_sensor"), "impairments.names", "must be a list"),
    (changed(names=["speed_sensor", 3]), "impairments.names", "must be a list"),
    (changed(names=["1speed", "torque_estimate", "force_link"]), "impairments.names",
     "'1speed' is not a valid ROS name token"),
    (changed(names=["_speed"]), "impairments.names", "'_speed' is not a valid ROS name token"),
    (changed(names=["speed-sensor"]), "impairments.names", "not a valid ROS name token"),
    (changed(names=["speed__sensor"]), "impairments.names", "not a valid ROS name token"),
    ({**changed(names=["names"]), "impairments.names.topic": "slip"}, "impairments.names",
     "'names' is reserved"),
    (changed(names=["publish_truth"]), "impairments.names", "'publish_truth' is reserved"),
    (changed(names=["speed_sensor", "speed_sensor", "torque_estimate", "force_link"]),
     "impairments.names", "names 'speed_sensor' twice"),
    (changed(names=["speed_sensor", "torque_estimate", "force_link", "extra"]),
     "impairments.names", "impairment 'extra' has no section 'impairments.extra'"),
    (changed(names=["speed_sensor", "torque_estimate"]), f"{LINK}.topic",
     "'force_link' is not listed in impairments.names"),
    ({**EXAMPLE, "impairments.force_link": 3}, "impairments.force_link", "must be a mapping"),
    ({"impairments": 3}, "impairments", "must be a mapping"),
    (changed(publish_truth=1), "impairments.publish_truth", "must be true or false"),
    (changed(speed_sensor__noise=0.1), f"{SPEED}.noise",
     "did you mean 'noise_std'? an impairment takes topic, field, joint, bias, noise_std, "
     "quantization, hold_periods, stuck_at, delay, drop_rate, seed"),
    (changed(force_link__topic=None), f"{LINK}.topic", "every impairment needs its topic"),
    (changed(force_link__topic=""), f"{LINK}.topic", "must be a non-empty string"),
    (changed(force_link__topic=" "), f"{LINK}.topic", "must be a non-empty string"),
    (changed(force_link__topic=5), f"{LINK}.topic", "must be a non-empty string"),
    (changed(torque_estimate__field=1), f"{TORQUE}.field", "must be a non-empty string"),
    (changed(speed_sensor__joint=["base_shaft"]), f"{SPEED}.joint",
     "must be a non-empty string"),
    (changed(speed_sensor__bias=float("inf")), f"{SPEED}.bias", "must be finite"),
    (changed(speed_sensor__bias=True), f"{SPEED}.bias", "must be a number"),
    (changed(speed_sensor__bias="0.2"), f"{SPEED}.bias", "must be a number"),
    (changed(speed_sensor__noise_std=-0.1), f"{SPEED}.noise_std", "must be at least 0"),
    (changed(speed_sensor__noise_std=1.000001e6), f"{SPEED}.noise_std", "must be at most 1e+06"),
    (changed(speed_sensor__noise_std=float("nan")), f"{SPEED}.noise_std", "must be finite"),
    (changed(speed_sensor__quantization=1e-13), f"{SPEED}.quantization",
     "must be 0 (off) or at least 1e-12"),
    (changed(speed_sensor__quantization=-0.1), f"{SPEED}.quantization", "must be at least 0"),
    (changed(speed_sensor__quantization=2e6), f"{SPEED}.quantization", "must be at most 1e+06"),
    (changed(torque_estimate__hold_periods=0), f"{TORQUE}.hold_periods", "must be at least 1"),
    (changed(torque_estimate__hold_periods=2.0), f"{TORQUE}.hold_periods",
     "must be a whole number"),
    (changed(torque_estimate__hold_periods=True), f"{TORQUE}.hold_periods",
     "must be a whole number"),
    (changed(torque_estimate__stuck_at=-0.001), f"{TORQUE}.stuck_at", "must be at least 0"),
    (changed(torque_estimate__stuck_at=float("inf")), f"{TORQUE}.stuck_at", "must be finite"),
    (changed(force_link__delay=-0.001), f"{LINK}.delay", "must be at least 0"),
    (changed(force_link__delay=0.0025), f"{LINK}.delay",
     "must be a whole number of publish periods (0.001 s at sim.publish_rate 1000 Hz); it is "
     "2.5"),
    (changed(force_link__delay=1e-13), f"{LINK}.delay", "must be a whole number"),
    (changed(force_link__delay=100.001), f"{LINK}.delay", "must be at most 100000 publish"),
    (changed(force_link__delay=False), f"{LINK}.delay", "must be a number"),
    (changed(force_link__drop_rate=1.01), f"{LINK}.drop_rate", "must be at most 1"),
    (changed(force_link__drop_rate=-0.01), f"{LINK}.drop_rate", "must be at least 0"),
    (changed(force_link__seed=-1), f"{LINK}.seed", "must be at least 0"),
    (changed(force_link__seed=3.0), f"{LINK}.seed", "must be a whole number"),
    (changed(force_link__seed=True), f"{LINK}.seed", "must be a whole number"),
    (changed(force_link__seed=2**63), f"{LINK}.seed", "must be at most"),
    (changed(torque_estimate__joint="base_shaft"), f"{TORQUE}.joint",
     "takes a JointState field (position, velocity, effort), and field is 'data'"),
    (changed(force_link__joint="base_shaft"), f"{LINK}.joint", "and field is not set"),
    (changed(force_link__bias=0.5), f"{LINK}.bias",
     "is a value effect: it needs a field"),
    (changed(force_link__hold_periods=2), f"{LINK}.hold_periods", "it needs a field"),
    (changed(force_link__stuck_at=1.0), f"{LINK}.stuck_at", "it needs a field"),
    (changed(torque_estimate__hold_periods=None), f"{TORQUE}.field",
     "has no value effect (bias, noise_std, quantization, hold_periods, stuck_at): drop the "
     "field for message effects only"),
    (only("idle", topic="normal_force", seed=4), "impairments.idle.topic",
     "impairment 'idle' has no effect"),
])
def test_a_configuration_refusal_names_its_parameter(values, name, says):
    error = refusal(values)
    assert error.name == name
    assert says in error.rule


def test_a_declared_value_effect_at_no_effect_keeps_its_field():
    """A live change to no effect (noise 0) stays accepted, so the field stays valid."""
    params = validate(changed(speed_sensor__bias=None, speed_sensor__quantization=None))
    assert params.replace({f"{SPEED}.noise_std": 0.0}).impairments.items[0].noise_std == 0.0


def test_a_refusal_in_a_file_names_the_file(tmp_path):
    path = tmp_path / "bad.yaml"
    document = yaml.safe_load(EXAMPLE_TEXT)
    document["/**"]["ros__parameters"]["impairments"]["force_link"]["drop_rate"] = 2.0
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(ParameterError) as caught:
        load_params(path)
    assert caught.value.name == f"{LINK}.drop_rate" and str(path) in str(caught.value)


# Refusals against the plant, each by the parameter it names.

def test_the_topics_an_impairment_may_name_by_message_type():
    assert impairable_topics(validate({})) == {
        "joint_states": "JointState", "temperature": "Temperature",
        **dict.fromkeys(("clutch_torque", "slip", "applied_normal_force", "power",
                         "shift_position"), "Float64"),
        **dict.fromkeys(("locked", "engaged", "faulted"), "Bool"),
        **dict.fromkeys(("normal_force", "shift_force", "drive_torque", "load_torque"),
                        "Float64"),
        "joint_commands": "JointState"}


def test_an_actuator_model_adds_its_signals_and_command_not_its_truth():
    topics = impairable_topics(load_params(HYDRAULIC))
    assert topics["actuator_position"] == topics["actuator_pressure"] == "Float64"
    assert topics["pressure_command"] == "Float64"
    assert not any(topic.startswith("truth/") for topic in topics)
    assert "normal_force" not in topics  # the hydraulic clutch refuses it


def test_springs_topics_may_be_impaired():
    params = load_params(SHUFFLE, only("twist", topic="halfshaft/twist", field="data",
                                       noise_std=1e-4))
    check_impairments(params)


@pytest.mark.parametrize(("values", "path", "name", "says"), [
    (changed(torque_estimate__topic="torque"), None, f"{TORQUE}.topic",
     "is no state or command topic of this plant (joint_states, temperature, clutch_torque"),
    (changed(torque_estimate__topic="events"), None, f"{TORQUE}.topic", "is no state or"),
    (only("t", topic="truth/kiss_point", field="data", bias=1e-3), HYDRAULIC,
     "impairments.t.topic", "is no state or command topic"),
    (only("f", topic="normal_force", delay=0.001), HYDRAULIC, "impairments.f.topic",
     "is no state or command topic"),
    (only("a", topic="actuator_position", field="data", bias=1e-3), None,
     "impairments.a.topic", "is no state or command topic"),  # the ideal actuator has none
    (changed(torque_estimate__topic="c1/clutch_torque"), None, f"{TORQUE}.topic",
     "is no state or command topic"),
    (only("c", topic="clutch_torque", field="data", bias=1.0), DCT, "impairments.c.topic",
     "is no state or command topic of this plant (joint_states, c1/temperature"),
    (changed(torque_estimate__field="velocity", torque_estimate__joint="base_shaft"), None,
     f"{TORQUE}.field", "is no numeric field of clutch_torque (Float64: data)"),
    (changed(speed_sensor__field="data", speed_sensor__joint=None), None, f"{SPEED}.field",
     "is no numeric field of joint_states (JointState: position, velocity, effort)"),
    (only("t", topic="temperature", field="data", bias=1.0), None, "impairments.t.field",
     "(Temperature: temperature)"),
    (only("n", topic="normal_force", field="effort", joint="base_shaft", bias=1.0), None,
     "impairments.n.field", "(Float64: data)"),
    (changed(speed_sensor__joint=None), None, f"{SPEED}.joint",
     "a JointState field needs one of the plant's shaft joints (base_shaft, follower_shaft)"),
    (changed(speed_sensor__joint="clutch_actuator"), None, f"{SPEED}.joint",
     "needs one of the plant's shaft joints (base_shaft, follower_shaft): an actuator joint's "
     "values are impaired on their own topics"),
    (changed(speed_sensor__joint=""), None, f"{SPEED}.joint", "needs one of the plant's"),
    (only("s", topic="joint_states", field="velocity", joint="base_shaft", bias=1.0), DCT,
     "impairments.s.joint", "(engine, odd, even, output)"),
    (only("b", topic="locked", field="data", noise_std=0.1), None, "impairments.b.noise_std",
     "locked is a Bool: it takes message effects and stuck_at only"),
    (only("b", topic="engaged", field="data", stuck_at=1.0, hold_periods=2), None,
     "impairments.b.hold_periods", "is a Bool"),
    (changed(speed_sensor__topic="clutch_torque", speed_sensor__field="data",
             speed_sensor__joint=None), None, f"{TORQUE}.field",
     "impairment 'speed_sensor' changes this field already: one impairment per field"),
    ({**changed(names=["speed_sensor", "torque_estimate", "force_link", "late"]),
      "impairments.late.topic": "normal_force", "impairments.late.drop_rate": 0.1}, None,
     "impairments.late.drop_rate",
     "impairment 'force_link' delays or drops normal_force already: at most one impairment "
     "with message effects per topic"),
    ({**changed(names=["speed_sensor", "torque_estimate", "force_link", "late"]),
      "impairments.late.topic": "clutch_torque", "impairments.late.delay": 0.003}, None,
     "impairments.late.delay", "impairment 'torque_estimate' delays or drops clutch_torque"),
    ({**changed(speed_sensor__drop_rate=0.01), "sim.mode": "triggered"}, None,
     f"{SPEED}.drop_rate", "must be 0 on joint_states in sim.mode triggered"),
    # joint_commands: a joint's effort where the plant takes one, a position likewise.
    (only("j", topic="joint_commands", field="velocity", joint="clutch_actuator", bias=1.0),
     None, "impairments.j.joint", "joint_commands' velocity needs a joint with that command "
     "(none)"),
    (only("j", topic="joint_commands", field="effort", joint="base_shaft", bias=1.0), None,
     "impairments.j.joint",
     "joint_commands' effort needs a joint with that command (clutch_actuator)"),
    (only("j", topic="joint_commands", field="position", joint="clutch_actuator", bias=1.0),
     None, "impairments.j.joint", "joint_commands' position needs a joint with that command "
     "(none)"),
    (only("j", topic="joint_commands", field="effort", bias=1.0), None, "impairments.j.joint",
     "joint_commands' effort needs a joint with that command"),
    (only("j", topic="joint_commands", field="data", bias=1.0), None, "impairments.j.field",
     "is no numeric field of joint_commands (JointState: position, velocity, effort)"),
    ({"impairments.names": ["a", "b"], "impairments.a.topic": "joint_commands",
      "impairments.a.delay": 0.001, "impairments.b.topic": "joint_commands",
      "impairments.b.drop_rate": 0.1}, None, "impairments.b.drop_rate",
     "impairment 'a' delays or drops joint_commands already"),
])
def test_a_plant_refusal_names_its_parameter(values, path, name, says):
    error = plant_refusal(values, path)
    assert error.name == name
    assert says in error.rule


def test_a_field_and_message_effects_on_other_topics_are_independent():
    """One topic's field and another impairment's message effects on the same topic are
    fine; so are drops of joint_states outside triggered mode and its delay in it."""
    values = {**changed(names=["speed_sensor", "torque_estimate", "force_link", "late"]),
              "impairments.late.topic": "joint_states", "impairments.late.drop_rate": 0.1}
    check_impairments(validate(values))
    check_impairments(validate({**changed(speed_sensor__delay=0.001), "sim.mode": "triggered"}))
    check_impairments(validate(changed(force_link__topic="drive_torque", force_link__field="data",
                                       force_link__noise_std=0.5)))


def test_joint_commands_takes_message_effects_and_each_commanded_joints_value_effects():
    """ros2_control's commands: the whole message delayed or dropped, a commanded joint's
    effort (or an electromechanical actuator's position) changed."""
    message = only("link", topic="joint_commands", delay=0.002, drop_rate=0.01)
    check_impairments(validate(message))
    check_impairments(validate({
        **message, "impairments.names": ["link", "force", "torque"],
        "joints.effort_command_joints": ["base_shaft", "clutch_actuator"],
        **{f"impairments.force.{key}": value for key, value in (
            ("topic", "joint_commands"), ("field", "effort"), ("joint", "clutch_actuator"),
            ("noise_std", 5.0))},
        **{f"impairments.torque.{key}": value for key, value in (
            ("topic", "joint_commands"), ("field", "effort"), ("joint", "base_shaft"),
            ("bias", 1.0))}}))
    check_impairments(load_params(CONFIG / "actuators/electromechanical_dry_clutch.yaml", only(
        "travel", topic="joint_commands", field="position", joint="clutch_actuator",
        quantization=1e-5)))



def test_a_run_names_a_bad_topic_before_it_starts():
    with pytest.raises(ParameterError, match=r"impairments.force_link.topic"):
        scenario_params(validate({**EXAMPLE, "impairments.force_link.topic": "c1/normal_force"}),
                        parse_scenario({"duration": 0.01}))
