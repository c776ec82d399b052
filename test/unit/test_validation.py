"""Every validation rule: one message naming the parameter, the value and the rule."""


import pytest
import yaml

from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.config.params_file import ConfigFileError, load_params
from clutch_sim.config.schema import PARAMETERS
from support import CONFIG

TEMPERATURE_MODEL = {"friction.model": "temperature"}
MATRIX_MODEL = {"friction.model": "temperature_velocity"}

CASES = [
    # (values, parameter named, words of the rule)
    ({"geometry.inner_diameter": 0.2}, "geometry.inner_diameter", "less than geometry.outer"),
    ({"geometry.inner_diameter": 0.15}, "geometry.inner_diameter", "less than geometry.outer"),
    ({"geometry.outer_diameter": -1.0}, "geometry.outer_diameter", "at least 0.001"),
    ({"geometry.outer_diameter": 11.0}, "geometry.outer_diameter", "at most 10"),
    ({"geometry.half_angle": 90.0}, "geometry.half_angle", "less than 90"),
    ({"geometry.half_angle": 0.0}, "geometry.half_angle", "at least 1"),
    ({"geometry.shift_linkage_control": "lever"}, "geometry.shift_linkage_control",
     "one of physical_signal, conserving_port"),
    ({"friction.static_coefficient": 0.3}, "friction.static_coefficient",
     "greater than the kinetic coefficient"),
    ({"friction.kinetic_coefficient": 0.0}, "friction.kinetic_coefficient", "greater than 0"),
    ({"friction.model": "velocity", "friction.static_coefficient": 0.29},
     "friction.static_coefficient", "greater than the kinetic coefficient (0.3)"),
    ({"friction.model": "velocity", "friction.relative_velocity_vector": [0.0, 100.0, 50.0]},
     "friction.relative_velocity_vector", "strictly increasing"),
    ({"friction.model": "velocity", "friction.relative_velocity_vector": [-1.0, 100.0, 200.0]},
     "friction.relative_velocity_vector", "at least 0"),
    ({"friction.model": "velocity", "friction.relative_velocity_vector": [0.0, 100.0]},
     "friction.kinetic_coefficient_vector", "as many values as friction.relative_velocity"),
    ({"friction.model": "velocity", "friction.interpolation": "smooth",
      "friction.relative_velocity_vector": [0.0, 100.0],
      "friction.kinetic_coefficient_vector": [0.3, 0.2]},
     "friction.relative_velocity_vector", "at least 3 breakpoints for smooth"),
    ({"friction.model": "velocity", "friction.relative_velocity_vector": [0.0],
      "friction.kinetic_coefficient_vector": [0.3]},
     "friction.relative_velocity_vector", "at least 2 breakpoints for linear"),
    ({**TEMPERATURE_MODEL, "friction.static_coefficient_vector": [0.35, 0.28, 0.3]},
     "friction.static_coefficient_vector", "at temperature 373.15 K"),
    ({**TEMPERATURE_MODEL, "friction.temperature_vector": [300.0, 300.0, 400.0]},
     "friction.temperature_vector", "strictly increasing"),
    ({**TEMPERATURE_MODEL, "friction.static_coefficient_vector": [0.35, 0.33]},
     "friction.static_coefficient_vector", "as many values as friction.temperature_vector"),
    ({**TEMPERATURE_MODEL, "friction.kinetic_coefficient_vector": [0.3, -0.1, 0.2]},
     "friction.kinetic_coefficient_vector", "greater than 0"),
    ({**MATRIX_MODEL, "friction.kinetic_coefficient_matrix": [0.3] * 8},
     "friction.kinetic_coefficient_matrix", "3 x 3 = 9 values"),
    ({**MATRIX_MODEL, "friction.kinetic_coefficient_matrix": [0.3] * 8 + [0.31]},
     "friction.static_coefficient_vector", "(0.31) at temperature 473.15 K"),
    ({"friction.interpolation": "cubic"}, "friction.interpolation", "one of linear, smooth"),
    ({"friction.extrapolation": "clip"}, "friction.extrapolation",
     "one of linear, nearest, error"),
    ({"friction.velocity_tolerance": 0.0}, "friction.velocity_tolerance", "greater than 0"),
    ({"friction.threshold_force": -1.0}, "friction.threshold_force", "at least 0"),
    ({"plant.base_inertia": 0.0}, "plant.base_inertia", "at least 1e-06"),
    ({"plant.follower_inertia": -0.2}, "plant.follower_inertia", "at least 1e-06"),
    ({"plant.follower_inertia": 1e-300}, "plant.follower_inertia", "at least 1e-06"),
    ({"plant.base_inertia": 1e5}, "plant.base_inertia", "at most 10000"),
    ({"plant.base_damping": 1e200}, "plant.base_damping", "at most 10000"),
    ({"friction.static_coefficient": 1e200}, "friction.static_coefficient", "at most 2"),
    ({**TEMPERATURE_MODEL, "friction.static_coefficient_vector": [0.35, 1e200, 0.3]},
     "friction.static_coefficient_vector", "at most 2"),
    ({"plant.drive_torque": 2e6}, "plant.drive_torque", "within limits.max_torque (1e+06)"),
    ({"limits.max_torque": 10.0, "plant.load_torque": -11.0}, "plant.load_torque",
     "within limits.max_torque (10)"),
    ({"initial.base_speed": -2e5}, "initial.base_speed", "within limits.max_speed (100000)"),
    ({"thermal.initial_temperature": 6000.0}, "thermal.initial_temperature",
     "within limits.max_temperature (5000)"),
    ({"limits.max_force": 0.0}, "limits.max_force", "greater than 0"),
    ({"limits.max_speed": 1e300}, "limits.max_speed", "at most 1e+07"),
    ({"plant.drive_torque": float("nan")}, "plant.drive_torque", "finite"),
    ({"plant.load_torque": float("inf")}, "plant.load_torque", "finite"),
    ({"thermal.mass": 0.0}, "thermal.mass", "at least 0.001"),
    ({"thermal.ambient_conductance": -1.0}, "thermal.ambient_conductance", "at least 0"),
    ({"initial.locked": True, "initial.base_speed": 10.0}, "initial.follower_speed",
     "must equal initial.base_speed"),
    ({"initial.locked": "yes"}, "initial.locked", "true or false"),
    ({"faults.behavior": "explode"}, "faults.behavior", "one of cannot_transmit_power"),
    ({"faults.trigger": "manual"}, "faults.trigger", "one of time, temperature, external"),
    ({"faults.trigger_time": -1.0}, "faults.trigger_time", "at least 0"),
    ({"sim.step_rate": 1500.0}, "sim.step_rate", "whole multiple of sim.publish_rate"),
    ({"sim.step_rate": 500.0}, "sim.step_rate", "whole multiple of sim.publish_rate"),
    ({"sim.publish_rate": 0.0}, "sim.publish_rate", "greater than 0"),
    ({"sim.mode": "fast"}, "sim.mode", "one of realtime, lockstep"),
    ({"sim.command_timeout": -0.1}, "sim.command_timeout", "at least 0"),
    ({"joints.base_name": ""}, "joints.base_name", "non-empty string"),
    ({"joints.follower_name": "base_shaft"}, "joints.follower_name", "differ"),
    ({"plant.base_inertia": "heavy"}, "plant.base_inertia", "must be a number"),
    ({"friction.temperature_vector": 5.0}, "friction.temperature_vector", "list of numbers"),
    ({"plant.base_inertai": 1.0}, "plant.base_inertai", "did you mean 'plant.base_inertia'"),
]


@pytest.mark.parametrize(("values", "name", "rule"), CASES)
def test_rule_is_enforced_with_a_message_naming_parameter_value_and_rule(values, name, rule):
    with pytest.raises(ParameterError) as caught:
        validate(values)
    message = str(caught.value)
    assert caught.value.name == name
    assert message.startswith(f"parameter '{name}' = ")
    assert rule in message
    assert _show(values.get(name, caught.value.value)) in message


def _show(value):
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return repr(value) if isinstance(value, str) else str(value)


def test_defaults_are_valid_and_integers_are_accepted_as_floats():
    params = validate({"sim.step_rate": 20000, "plant.base_inertia": 1})
    assert params["sim.step_rate"] == 20000.0 and isinstance(params["sim.step_rate"], float)
    assert params["geometry.outer_diameter"] == 0.150
    assert params["friction.static_coefficient"] == 0.35
    assert params["friction.kinetic_coefficient"] == 0.30
    assert params["friction.velocity_tolerance"] == 0.001
    assert params["friction.threshold_force"] == 1.0
    assert (params["thermal.mass"], params["thermal.initial_temperature"]) == (50.0, 300.0)


def test_shipped_config_lists_every_parameter_with_its_default():
    document = yaml.safe_load((CONFIG / "cone_clutch.yaml").read_text())
    from clutch_sim.config.params_file import flatten

    values = flatten(document["/**"]["ros__parameters"])
    # An implied default follows other parameters: the file shows it commented out.
    assert set(values) == {spec.name for spec in PARAMETERS if not spec.implied}
    assert all(f"# {spec.name.split('.', 1)[1]}: " in (CONFIG / "cone_clutch.yaml").read_text()
               for spec in PARAMETERS if spec.implied)
    for spec in PARAMETERS:
        if spec.implied:
            continue
        shipped = tuple(values[spec.name]) if isinstance(values[spec.name], list) else \
            values[spec.name]
        assert shipped == spec.default, spec.name


def test_shipped_config_is_written_from_the_schema():
    from clutch_sim.config.document import parameters_file_text

    assert (CONFIG / "cone_clutch.yaml").read_text() == parameters_file_text(), (
        "regenerate: python -m clutch_sim.config.document > config/cone_clutch.yaml")


@pytest.mark.parametrize("name", ["cone_clutch", "friction_velocity", "friction_temperature",
                                  "friction_temperature_velocity", "conserving_port",
                                  "faults_enabled"])
def test_every_shipped_config_loads(name):
    load_params(CONFIG / f"{name}.yaml")


def test_params_file_layouts(tmp_path):
    for key in ("clutch_sim", "/**", "/clutch/clutch_sim"):
        path = tmp_path / "p.yaml"
        path.write_text(yaml.safe_dump({key: {"ros__parameters": {"plant": {"base_inertia": 2}}}}))
        assert load_params(path)["plant.base_inertia"] == 2.0


def test_params_file_errors_name_the_file(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigFileError, match="missing.yaml"):
        load_params(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("clutch_sim: [unclosed\n")
    with pytest.raises(ConfigFileError, match="not valid YAML at line"):
        load_params(broken)
    other = tmp_path / "other.yaml"
    other.write_text("other_node:\n  ros__parameters: {a: 1}\n")
    with pytest.raises(ConfigFileError, match="no section for node 'clutch_sim'"):
        load_params(other)
    bad_value = tmp_path / "bad.yaml"
    bad_value.write_text("clutch_sim:\n  ros__parameters:\n    thermal: {mass: -5.0}\n")
    with pytest.raises(ParameterError, match=r"thermal.mass' = -5.0: must be at least 0.001 "
                                             r"\(in .*bad.yaml\)"):
        load_params(bad_value)
