"""Driveline configuration: shafts, clutches and gears validated as a whole, every refusal
naming the parameter and the element it concerns."""

import pytest

from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.config.params_file import load_params
from support import CONFIG

DCT = CONFIG / "drivelines/dct.yaml"
DCT_SHAFTS = ("engine", "odd", "even", "output")


def minimal() -> dict[str, object]:
    """Shafts a, b, c: clutch c1 joins a to b, gear g1 (ratio 2) joins b to c."""
    return {
        "driveline.shafts": ["a", "b", "c"],
        "driveline.clutches": ["c1"],
        "driveline.gears": ["g1"],
        "shafts.a.inertia": 0.1,
        "shafts.b.inertia": 0.2,
        "shafts.c.inertia": 0.3,
        "clutches.c1.base": "a",
        "clutches.c1.follower": "b",
        "gears.g1.base": "b",
        "gears.g1.follower": "c",
        "gears.g1.ratio": 2.0,
    }


def without(values: dict[str, object], *names: str) -> dict[str, object]:
    return {name: value for name, value in values.items() if name not in names}


def refusal(values: dict[str, object]) -> ParameterError:
    with pytest.raises(ParameterError) as caught:
        validate(values)
    return caught.value


# A loop a -> b -> c and a -> c: 1.1 * 1.1 is 1.2100000000000002 in floats, not 1.21.
GEAR_LOOP = {
    "driveline.gears": ["g1", "g2", "g3"],
    "gears.g1.base": "a", "gears.g1.follower": "b", "gears.g1.ratio": 1.1,
    "gears.g2.base": "b", "gears.g2.follower": "c", "gears.g2.ratio": 1.1,
    "gears.g3.base": "a", "gears.g3.follower": "c", "gears.g3.ratio": 1.21,
}


# Accepted configurations.

def test_without_driveline_names_validation_is_the_single_clutch_one():
    params = validate({"plant.base_inertia": 0.5})
    assert params.driveline is None
    assert params["plant.base_inertia"] == 0.5


def test_shaft_damping_torque_and_initial_speed_default_to_zero():
    shaft = validate(minimal()).driveline.shafts[0]
    assert (shaft.inertia_kg_m2, shaft.damping_nm_s_rad, shaft.torque_nm,
            shaft.initial_speed_rad_s) == (0.1, 0.0, 0.0, 0.0)


def test_dct_file_keeps_the_listed_shaft_order():
    params = load_params(DCT)
    assert tuple(shaft.name for shaft in params.driveline.shafts) == DCT_SHAFTS


def test_dct_clutch_c1_takes_its_own_kinetic_coefficient():
    c1 = load_params(DCT).driveline.clutches[0]
    assert c1.name == "c1"
    assert c1.params["friction.kinetic_coefficient"] == 0.28
    assert c1.params["thermal.mass"] == 50.0


def test_dct_clutch_c2_takes_the_top_level_kinetic_coefficient_and_its_own_thermal_mass():
    c2 = load_params(DCT).driveline.clutches[1]
    assert c2.name == "c2"
    assert c2.params["friction.kinetic_coefficient"] == 0.30
    assert c2.params["thermal.mass"] == 60.0


def test_live_top_level_change_reaches_c2_but_not_c1_which_overrides_it():
    changed = load_params(DCT).replace({"friction.kinetic_coefficient": 0.25})
    c1, c2 = changed.driveline.clutches
    assert c1.params["friction.kinetic_coefficient"] == 0.28
    assert c2.params["friction.kinetic_coefficient"] == 0.25


def test_negative_gear_ratio_is_accepted():
    values = minimal() | {"gears.g1.ratio": -2.0, "shafts.b.initial_speed": 10.0,
                          "shafts.c.initial_speed": -5.0}
    assert validate(values).driveline.gears[0].ratio == -2.0


def test_consistent_gear_loop_whose_float_product_is_not_exactly_one_is_accepted():
    assert 1.1 * 1.1 != 1.21  # the premise: only a tolerance accepts this loop
    assert len(validate(minimal() | GEAR_LOOP).driveline.gears) == 3


def test_initial_speeds_within_the_relative_tolerance_of_a_gear_are_accepted():
    values = minimal() | {"shafts.b.initial_speed": 10.0,
                          "shafts.c.initial_speed": 5.0 * (1 + 1e-10)}
    assert validate(values).driveline.shafts[2].initial_speed_rad_s == 5.0 * (1 + 1e-10)


def test_one_dct_clutch_may_start_locked_at_zero_speeds():
    overrides = {f"shafts.{shaft}.initial_speed": 0.0 for shaft in DCT_SHAFTS}
    params = load_params(DCT, overrides | {"clutches.c1.initial.locked": True})
    assert [c.params["initial.locked"] for c in params.driveline.clutches] == [True, False]


# Sections and names.

@pytest.mark.parametrize("section, name", [("shafts", "d"), ("clutches", "c2"),
                                           ("gears", "g2")])
def test_listed_name_without_a_section_is_refused(section, name):
    listed = minimal()[f"driveline.{section}"] + [name]
    error = refusal(minimal() | {f"driveline.{section}": listed})
    assert error.name == f"driveline.{section}"
    assert f"'{section}.{name}'" in str(error)


def test_section_of_an_unlisted_shaft_is_refused():
    error = refusal(minimal() | {"shafts.z.inertia": 1.0})
    assert error.name == "shafts.z.inertia"
    assert "'z' is not listed in driveline.shafts" in str(error)


def test_unknown_driveline_parameter_is_refused():
    assert refusal(minimal() | {"driveline.motors": ["m"]}).name == "driveline.motors"


def test_driveline_without_shafts_is_refused():
    error = refusal(without(minimal(), "driveline.shafts"))
    assert error.name == "driveline.shafts"
    assert "at least one shaft" in str(error)


@pytest.mark.parametrize("lists", [
    {"driveline.shafts": ["a", "b", "c", "a"]},
    {"driveline.gears": ["a"]},
    {"driveline.gears": ["c1"]},
])
def test_duplicate_name_is_refused(lists):
    (list_name, listed), = lists.items()
    duplicate = listed[-1]
    error = refusal(minimal() | lists)
    assert error.name == list_name
    assert f"'{duplicate}' is already the name of a" in str(error)


@pytest.mark.parametrize("bad", ["1a", "a__b", "a-b", ""])
def test_name_that_is_no_ros_name_token_is_refused(bad):
    error = refusal(minimal() | {"driveline.clutches": ["c1", bad]})
    assert error.name == "driveline.clutches"
    assert f"'{bad}' is not a valid ROS name token" in str(error)


@pytest.mark.parametrize("name, value", [
    ("plant.base_inertia", 0.5), ("plant.load_torque", 1.0), ("initial.base_speed", 0.0),
    ("initial.follower_speed", 0.0), ("joints.base_name", "input"),
])
def test_single_clutch_plant_parameter_is_refused_with_a_driveline(name, value):
    error = refusal(minimal() | {name: value})
    assert error.name == name
    assert "not used with a driveline" in str(error)


# Shafts.

def test_shaft_without_inertia_is_refused():
    error = refusal(without(minimal(), "shafts.b.inertia") | {"shafts.b.damping": 0.1})
    assert error.name == "shafts.b.inertia"
    assert "needs its inertia" in str(error)


@pytest.mark.parametrize("inertia, rule", [(0.0, "at least 1e-06"), (1e-7, "at least 1e-06"),
                                           (1e5, "at most 10000")])
def test_shaft_inertia_outside_its_range_is_refused(inertia, rule):
    error = refusal(minimal() | {"shafts.b.inertia": inertia})
    assert error.name == "shafts.b.inertia"
    assert rule in str(error)


def test_negative_shaft_damping_is_refused():
    error = refusal(minimal() | {"shafts.a.damping": -0.1})
    assert error.name == "shafts.a.damping"
    assert "at least 0" in str(error)


def test_shaft_torque_beyond_max_torque_is_refused():
    error = refusal(minimal() | {"limits.max_torque": 10.0, "shafts.a.torque": -11.0})
    assert error.name == "shafts.a.torque"
    assert "within limits.max_torque (10)" in str(error)


def test_shaft_initial_speed_beyond_max_speed_is_refused():
    values = minimal() | {"limits.max_speed": 100.0, "shafts.b.initial_speed": 200.0,
                          "shafts.c.initial_speed": 100.0}
    error = refusal(values)
    assert error.name == "shafts.b.initial_speed"
    assert "within limits.max_speed (100)" in str(error)


def test_unknown_shaft_field_is_refused_with_a_hint():
    error = refusal(minimal() | {"shafts.a.inertial": 0.1})
    assert error.name == "shafts.a.inertial"
    assert "did you mean 'shafts.a.inertia'" in str(error)


def test_shaft_joined_to_nothing_is_refused():
    error = refusal(minimal() | {"driveline.shafts": ["a", "b", "c", "d"],
                                 "shafts.d.inertia": 1.0})
    assert error.name == "shafts.d"
    assert "joined to nothing" in str(error)


def test_initial_speeds_that_disagree_with_a_gear_name_the_gear():
    error = refusal(minimal() | {"shafts.b.initial_speed": 10.0,
                                 "shafts.c.initial_speed": 4.0})
    assert error.name == "gears.g1.ratio"
    assert "initial speeds disagree" in str(error)


def test_initial_speeds_off_a_gear_by_more_than_the_tolerance_are_refused():
    error = refusal(minimal() | {"shafts.b.initial_speed": 10.0,
                                 "shafts.c.initial_speed": 5.0 * (1 + 1e-8)})
    assert error.name == "gears.g1.ratio"


def test_clutch_starting_locked_between_unequal_speeds_is_refused():
    values = minimal() | {"clutches.c1.initial.locked": True, "shafts.b.initial_speed": 4.0,
                          "shafts.c.initial_speed": 2.0}
    error = refusal(values)
    assert error.name == "shafts.b.initial_speed"
    assert "when clutch 'c1' starts locked" in str(error)


# Clutch and gear ends.

@pytest.mark.parametrize("end", ["base", "follower"])
def test_clutch_without_an_end_is_refused(end):
    error = refusal(without(minimal(), f"clutches.c1.{end}"))
    assert error.name == f"clutches.c1.{end}"
    assert "must name a shaft of driveline.shafts" in str(error)


def test_clutch_naming_an_unknown_shaft_is_refused():
    error = refusal(minimal() | {"clutches.c1.base": "crank"})
    assert error.name == "clutches.c1.base"
    assert "'crank'" in str(error)


def test_gear_naming_an_unknown_shaft_is_refused():
    error = refusal(minimal() | {"gears.g1.follower": "wheel"})
    assert error.name == "gears.g1.follower"
    assert "'wheel'" in str(error)


def test_clutch_joining_a_shaft_to_itself_is_refused():
    error = refusal(minimal() | {"clutches.c1.follower": "a"})
    assert error.name == "clutches.c1.follower"
    assert "joins shaft 'a' to itself" in str(error)


def test_gear_joining_a_shaft_to_itself_is_refused():
    error = refusal(minimal() | {"gears.g1.base": "c"})
    assert error.name == "gears.g1.follower"
    assert "joins shaft 'c' to itself" in str(error)


# Gear ratios.

def test_gear_without_ratio_is_refused():
    error = refusal(without(minimal(), "gears.g1.ratio"))
    assert error.name == "gears.g1.ratio"
    assert "needs its ratio" in str(error)


def test_zero_gear_ratio_is_refused():
    error = refusal(minimal() | {"gears.g1.ratio": 0.0})
    assert error.name == "gears.g1.ratio"
    assert "non-zero" in str(error)


def test_gear_loop_whose_ratios_disagree_names_the_closing_gear():
    error = refusal(minimal() | GEAR_LOOP | {"gears.g3.ratio": 1.25})
    assert error.name == "gears.g3.ratio"
    assert "rigid loop of gears whose ratios disagree" in str(error)


@pytest.mark.parametrize("relative_error, refused", [(1e-7, True), (1e-11, False)])
def test_a_gear_loop_is_refused_only_beyond_the_relative_tolerance(relative_error, refused):
    values = minimal() | GEAR_LOOP | {"gears.g3.ratio": 1.21 * (1 + relative_error)}
    if refused:
        assert refusal(values).name == "gears.g3.ratio"
    else:
        assert len(validate(values).driveline.gears) == 3


def test_dct_clutches_both_starting_locked_across_different_ratios_are_refused():
    overrides = {f"shafts.{shaft}.initial_speed": 0.0 for shaft in DCT_SHAFTS}
    overrides |= {"clutches.c1.initial.locked": True, "clutches.c2.initial.locked": True}
    with pytest.raises(ParameterError) as caught:
        load_params(DCT, overrides)
    assert caught.value.name == "clutches.c2.initial.locked"
    assert "cannot start locked" in str(caught.value)


# Each clutch validated as a single clutch.

def test_clutch_static_coefficient_below_its_kinetic_one_names_the_clutch_parameter():
    error = refusal(minimal() | {"clutches.c1.friction.static_coefficient": 0.29})
    assert error.name == "clutches.c1.friction.static_coefficient"
    assert "greater than the kinetic coefficient (0.3)" in str(error)


def test_clutch_value_out_of_range_names_the_clutch_parameter():
    error = refusal(minimal() | {"clutches.c1.thermal.mass": 0.0})
    assert error.name == "clutches.c1.thermal.mass"
    assert "at least 0.001" in str(error)


def test_top_level_value_broken_only_by_one_clutch_override_names_that_clutch():
    values = minimal() | {"driveline.clutches": ["c1", "c2"], "clutches.c2.base": "a",
                          "clutches.c2.follower": "c", "friction.static_coefficient": 0.32,
                          "clutches.c2.friction.kinetic_coefficient": 0.33}
    error = refusal(values)
    assert error.name == "friction.static_coefficient"
    assert "(in clutch 'c2')" in str(error)


def test_clutch_parameter_outside_the_clutch_sections_is_refused():
    error = refusal(minimal() | {"clutches.c1.sim.step_rate": 500.0})
    assert error.name == "clutches.c1.sim.step_rate"
    assert "unknown parameter" in str(error)


def test_refusal_from_a_file_names_the_clutch_parameter_and_the_file():
    with pytest.raises(ParameterError) as caught:
        load_params(DCT, {"clutches.c1.friction.static_coefficient": 0.27})
    assert caught.value.name == "clutches.c1.friction.static_coefficient"
    assert str(DCT) in str(caught.value)


def test_a_top_level_lock_the_gears_contradict_names_the_top_level_parameter_and_clutch():
    overrides = {f"shafts.{shaft}.initial_speed": 0.0 for shaft in DCT_SHAFTS}
    with pytest.raises(ParameterError) as caught:
        load_params(DCT, overrides | {"initial.locked": True})
    assert caught.value.name == "initial.locked"
    assert "clutch 'c2' cannot start locked" in str(caught.value)


def test_an_empty_element_section_is_refused_as_not_a_mapping():
    error = refusal(minimal() | {"clutches.c1": None})
    assert error.name == "clutches.c1"
    assert "must be a mapping of the clutch's parameters" in str(error)


def test_a_list_in_place_of_the_shaft_sections_is_refused_as_not_a_mapping():
    error = refusal(minimal() | {"shafts": ["a"]})
    assert error.name == "shafts"
    assert "must be a mapping of shaft sections" in str(error)


def test_initial_speeds_that_disagree_with_a_gear_are_shown_in_full():
    error = refusal(minimal() | {"shafts.b.initial_speed": 10.0,
                                 "shafts.c.initial_speed": 5.00000005})
    assert "c 5.00000005 rad/s" in str(error)


@pytest.mark.parametrize(("name", "value"), [
    ("driveline.clutches", ["c1", "c2"]), ("clutches.c1.follower", "c"),
    ("gears.g1.ratio", 3.0), ("gears.g1.base", "a")])
def test_a_change_to_the_graph_is_refused_once_validated(name, value):
    params = validate(minimal())
    with pytest.raises(ParameterError) as caught:
        params.replace({name: value})
    assert caught.value.name == name and "fixed at start" in str(caught.value)


def test_a_change_of_a_shaft_or_clutch_value_is_taken_and_the_graph_may_be_restated():
    params = validate(minimal())
    changed = params.replace({"shafts.a.inertia": 0.5, "gears.g1.ratio": 2.0,
                              "clutches.c1.friction.kinetic_coefficient": 0.2})
    assert changed.driveline.shafts[0].inertia_kg_m2 == 0.5
    assert changed.driveline.clutches[0].params["friction.kinetic_coefficient"] == 0.2
