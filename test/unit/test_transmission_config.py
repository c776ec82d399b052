"""Transmission configuration (issue 23): planetary gear sets, ground, one-way clutches,
torsional springs and quadratic drag, validated by name; the speed constraint rows."""

import math
import re
import subprocess
import sys

import pytest

from clutch_sim.config.driveline import (
    Planetary,
    highest_spring_frequency_hz,
    is_graph_name,
)
from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.config.params_file import load_params
from clutch_sim.config.speed_constraints import (
    GROUND,
    clutch_row,
    gear_row,
    holds,
    planetary_row,
)
from support import ROOT, TRANSMISSION_EXAMPLE, parameters_file_text

STEP_RATE_HZ = 10000.0  # sim.step_rate's default


@pytest.fixture(scope="module")
def example_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("transmission") / "two_speed.yaml"
    path.write_text(parameters_file_text(TRANSMISSION_EXAMPLE),
                    encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def example(example_path) -> dict[str, object]:
    """The example's dotted values, as the loader read them."""
    return dict(load_params(example_path).given)


def refusal(values: dict[str, object]) -> ParameterError:
    with pytest.raises(ParameterError) as caught:
        validate(values)
    return caught.value


def without_section(values: dict[str, object], prefix: str) -> dict[str, object]:
    return {name: value for name, value in values.items() if not name.startswith(prefix)}


def at_speeds(values: dict[str, object], **speeds_rad_s: float) -> dict[str, object]:
    return values | {f"shafts.{shaft}.initial_speed": speed
                     for shaft, speed in speeds_rad_s.items()}


def two_shafts_on_a_spring(stiffness_nm_rad: float) -> dict[str, object]:
    """Shafts a and b of 1 kg m^2 joined by spring s only."""
    return {"driveline.shafts": ["a", "b"], "driveline.springs": ["s"],
            "shafts.a.inertia": 1.0, "shafts.b.inertia": 1.0,
            "springs.s.base": "a", "springs.s.follower": "b",
            "springs.s.stiffness": stiffness_nm_rad}


# The issue's example.

def test_the_issue_example_validates_as_given(example_path):
    driveline = load_params(example_path).driveline
    assert driveline.planetaries == (Planetary("p1", "sun", "ring", "carrier", 1.5),)
    assert driveline.gears == ()
    b_low = driveline.clutches[1]
    assert (b_low.name, b_low.base, b_low.follower, b_low.one_way) == (
        "b_low", "ring", GROUND, False)
    (halfshaft,) = driveline.springs
    assert (halfshaft.base, halfshaft.follower, halfshaft.stiffness_nm_rad,
            halfshaft.damping_nm_s_rad, halfshaft.initial_twist_rad) == (
        "carrier", "wheel", 8000.0, 5.0, 0.0)
    wheel = driveline.shafts[3]
    assert (wheel.name, wheel.quadratic_drag_nm_s2_rad2) == ("wheel", 0.02)
    assert driveline.shafts[0].quadratic_drag_nm_s2_rad2 == 0.0


def test_the_example_may_start_with_brake_and_clutch_both_locked_at_rest(example):
    values = example | {"clutches.b_low.initial.locked": True,
                        "clutches.c_high.initial.locked": True}
    assert [c.params["initial.locked"] for c in validate(values).driveline.clutches] == [
        True, True]


# The rows, against the issue's equations.

def test_a_planetary_row_holds_for_the_closed_form_speeds_with_one_member_held():
    planetary = Planetary("p", "s", "r", "c", 1.5)
    row = planetary_row(planetary)
    # Ring held: sun / carrier = 1 + ratio. Carrier held: sun / ring = -ratio.
    assert holds(row, {"s": 2.5 * 4.0, "r": 0.0, "c": 4.0})
    assert holds(row, {"s": -1.5 * 4.0, "r": 4.0, "c": 0.0})
    assert not holds(row, {"s": 10.0, "r": 0.0, "c": 4.0 * (1 + 1e-8)})


def test_ground_is_left_out_of_every_row(example):
    driveline = validate(example).driveline
    b_low, c_high = driveline.clutches[1], driveline.clutches[0]
    assert clutch_row(b_low) == {"ring": -1.0}
    assert clutch_row(c_high) == {"ring": 1.0, "sun": -1.0}
    held_carrier = Planetary("p", "s", "r", GROUND, 2.0)
    assert planetary_row(held_carrier) == {"s": 1.0, "r": 2.0}
    gear = validate(example | {"driveline.gears": ["g"], "gears.g.base": GROUND,
                               "gears.g.follower": "wheel", "gears.g.ratio": 3.0}
                    ).driveline.gears[0]
    assert gear_row(gear) == {"wheel": -3.0}


# Ground.

@pytest.mark.parametrize("section", ["shafts", "clutches", "gears", "planetaries", "springs"])
def test_ground_is_refused_as_the_name_of_any_element(example, section):
    listed = [*example[f"driveline.{section}"], GROUND]
    error = refusal(example | {f"driveline.{section}": listed})
    assert error.name == f"driveline.{section}"
    assert "'ground' is reserved" in str(error)


@pytest.mark.parametrize("element", ["clutches.c_high", "springs.halfshaft"])
def test_an_element_with_ground_at_both_ends_is_refused(example, element):
    error = refusal(example | {f"{element}.base": GROUND, f"{element}.follower": GROUND})
    assert error.name == f"{element}.follower"
    assert "joins ground to itself" in str(error)


def test_a_gear_with_ground_at_both_ends_is_refused(example):
    error = refusal(example | {"driveline.gears": ["g"], "gears.g.base": GROUND,
                               "gears.g.follower": GROUND, "gears.g.ratio": 2.0})
    assert error.name == "gears.g.follower"


@pytest.mark.parametrize("members, culprit", [
    ({"planetaries.p1.carrier": "sun"}, "planetaries.p1.carrier"),
    ({"planetaries.p1.ring": GROUND, "planetaries.p1.carrier": GROUND},
     "planetaries.p1.carrier"),
])
def test_a_planetary_naming_one_member_twice_is_refused(example, members, culprit):
    error = refusal(example | members)
    assert error.name == culprit
    assert "three different shafts" in str(error)


def test_a_planetary_member_naming_no_shaft_is_refused(example):
    error = refusal(example | {"planetaries.p1.ring": "annulus"})
    assert error.name == "planetaries.p1.ring"
    assert "'annulus'" in str(error) and "or ground" in str(error)


def test_every_element_may_name_ground_without_listing_it(example):
    values = example | {"planetaries.p1.ring": GROUND, "springs.halfshaft.base": GROUND,
                        "driveline.shafts": ["sun", "carrier", "wheel", "ring"],
                        "driveline.gears": ["g"], "gears.g.base": "wheel",
                        "gears.g.follower": GROUND, "gears.g.ratio": 2.0}
    driveline = validate(values).driveline
    assert driveline.planetaries[0].ring == GROUND
    assert driveline.springs[0].base == GROUND
    assert GROUND not in [shaft.name for shaft in driveline.shafts]


# Planetaries.

@pytest.mark.parametrize("ratio, rule", [(1.0, "greater than 1"), (0.5, "greater than 1"),
                                         (-2.0, "greater than 1"), (1e3 + 1, "at most 1000")])
def test_a_planetary_ratio_out_of_range_is_refused(example, ratio, rule):
    error = refusal(example | {"planetaries.p1.ratio": ratio})
    assert error.name == "planetaries.p1.ratio"
    assert rule in str(error)


def test_a_planetary_without_ratio_or_member_is_refused(example):
    error = refusal(without_section(example, "planetaries.p1.ratio"))
    assert error.name == "planetaries.p1.ratio" and "needs its ratio" in str(error)
    error = refusal(without_section(example, "planetaries.p1.carrier"))
    assert error.name == "planetaries.p1.carrier"


def test_an_unknown_planetary_field_is_refused_with_a_hint(example):
    error = refusal(example | {"planetaries.p1.ration": 2.0})
    assert error.name == "planetaries.p1.ration"
    assert "did you mean 'planetaries.p1.ratio'" in str(error)


def test_a_shaft_joined_only_through_a_planetary_is_joined():
    values = {"driveline.shafts": ["s", "r", "c"], "driveline.planetaries": ["p"],
              **{f"shafts.{shaft}.inertia": 0.1 for shaft in "src"},
              "planetaries.p.sun": "s", "planetaries.p.ring": "r",
              "planetaries.p.carrier": "c", "planetaries.p.ratio": 2.0}
    assert validate(values).driveline.planetaries[0].ratio == 2.0


# Springs and shafts' quadratic drag.

@pytest.mark.parametrize("field, value, rule", [
    ("stiffness", 0.0, "greater than 0"), ("stiffness", -1.0, "greater than 0"),
    ("stiffness", 2e9, "at most 1e+09"), ("damping", -0.1, "at least 0"),
    ("damping", 2e6, "at most 1e+06"), ("initial_twist", -1001.0, "at least -1000"),
])
def test_a_spring_value_out_of_range_is_refused(example, field, value, rule):
    error = refusal(example | {f"springs.halfshaft.{field}": value})
    assert error.name == f"springs.halfshaft.{field}"
    assert rule in str(error)


def test_a_spring_needs_its_stiffness_and_nothing_else(example):
    error = refusal(without_section(example, "springs.halfshaft.stiffness"))
    assert error.name == "springs.halfshaft.stiffness" and "needs its stiffness" in str(error)
    values = without_section(example, "springs.halfshaft.damping")
    spring = validate(without_section(values, "springs.halfshaft.initial_twist")
                      ).driveline.springs[0]
    assert (spring.damping_nm_s_rad, spring.initial_twist_rad) == (0.0, 0.0)


def test_an_unknown_spring_field_is_refused_with_a_hint(example):
    error = refusal(example | {"springs.halfshaft.stifness": 1.0})
    assert error.name == "springs.halfshaft.stifness"
    assert "did you mean 'springs.halfshaft.stiffness'" in str(error)


def test_a_shaft_joined_only_by_a_spring_is_joined_and_without_it_to_nothing(example):
    assert validate(example).driveline.shafts[3].name == "wheel"  # joined by halfshaft only
    error = refusal(without_section(example, "springs.") | {"driveline.springs": []})
    assert error.name == "shafts.wheel"
    assert "no clutch, gear, planetary or spring names it" in str(error)


@pytest.mark.parametrize("drag, rule", [(-0.01, "at least 0"), (1001.0, "at most 1000")])
def test_quadratic_drag_out_of_range_is_refused(example, drag, rule):
    error = refusal(example | {"shafts.wheel.quadratic_drag": drag})
    assert error.name == "shafts.wheel.quadratic_drag"
    assert rule in str(error)


# Names and sections.

@pytest.mark.parametrize("lists, duplicate, kind", [
    ({"driveline.planetaries": ["p1", "sun"]}, "sun", "shaft"),
    ({"driveline.springs": ["halfshaft", "p1"]}, "p1", "planetary"),
    ({"driveline.springs": ["halfshaft", "c_high"]}, "c_high", "clutch"),
])
def test_names_are_unique_across_every_kind_of_element(example, lists, duplicate, kind):
    error = refusal(example | lists)
    assert error.name == next(iter(lists))
    assert f"'{duplicate}' is already the name of a {kind}" in str(error)
    assert "planetaries and springs" in str(error)


@pytest.mark.parametrize("section, name", [("planetaries", "p2"), ("springs", "s2")])
def test_a_listed_planetary_or_spring_without_a_section_is_refused(example, section, name):
    error = refusal(example | {f"driveline.{section}": [*example[f"driveline.{section}"],
                                                        name]})
    assert error.name == f"driveline.{section}"
    assert f"'{section}.{name}'" in str(error)


def test_a_section_of_an_unlisted_spring_is_refused(example):
    error = refusal(example | {"springs.s2.stiffness": 1.0})
    assert error.name == "springs.s2.stiffness"
    assert "'s2' is not listed in driveline.springs" in str(error)


def test_an_unknown_driveline_list_names_the_new_ones(example):
    error = refusal(example | {"driveline.brakes": ["b"]})
    assert error.name == "driveline.brakes"
    assert "planetaries, springs" in str(error)


# One-way clutches.

def test_one_way_is_a_clutch_field_and_no_top_level_parameter(example):
    driveline = validate(example | {"clutches.b_low.one_way": True}).driveline
    assert [c.one_way for c in driveline.clutches] == [False, True]
    assert "unknown parameter" in str(refusal(example | {"one_way": True}))
    error = refusal(example | {"clutches.b_low.one_way": "yes"})
    assert error.name == "clutches.b_low.one_way" and "true or false" in str(error)


@pytest.mark.parametrize("clutch, speeds, slip", [
    ("c_high", {"sun": 10.0, "ring": 0.0, "carrier": 4.0}, -10.0),  # wF - wB = ring - sun
    ("b_low", {"sun": 2.5, "ring": 1.0, "carrier": 1.6}, -1.0),  # ground - ring
])
def test_a_one_way_clutch_starting_with_a_negative_slip_is_refused(example, clutch, speeds,
                                                                   slip):
    error = refusal(at_speeds(example, **speeds) | {f"clutches.{clutch}.one_way": True})
    assert error.name == f"clutches.{clutch}.one_way"
    assert "never goes negative" in str(error) and f"starts at {slip:g} rad/s" in str(error)


@pytest.mark.parametrize("clutch, speeds", [
    ("c_high", {"sun": 0.0, "ring": 10.0, "carrier": 6.0}),
    ("b_low", {"sun": -2.5, "ring": -1.0, "carrier": -1.6}),
])
def test_a_one_way_clutch_starting_with_a_forward_slip_is_accepted(example, clutch, speeds):
    values = at_speeds(example, **speeds) | {f"clutches.{clutch}.one_way": True}
    assert validate(values).driveline.shafts[1].initial_speed_rad_s == speeds["ring"]


# Constraints the gears, planetaries and locked clutches over-determine.

# Gears g1 (sun = 2 carrier) and g2 (ring = carrier) leave the planetary nothing but rest.
GEARS_AGAINST_P1 = {"driveline.gears": ["g1", "g2"],
                    "gears.g1.base": "sun", "gears.g1.follower": "carrier", "gears.g1.ratio": 2.0,
                    "gears.g2.base": "ring", "gears.g2.follower": "carrier",
                    "gears.g2.ratio": 1.0}


def test_a_planetary_that_contradicts_the_gears_is_refused_by_its_ratio(example):
    error = refusal(example | GEARS_AGAINST_P1)
    assert error.name == "planetaries.p1.ratio"
    assert "holds sun, ring, carrier at rest" in str(error)


def test_a_planetary_that_repeats_what_the_gears_fix_is_accepted(example):
    # sun = ring = carrier satisfies w_sun + ratio w_ring = (1 + ratio) w_carrier.
    values = example | GEARS_AGAINST_P1 | {"gears.g1.ratio": 1.0}
    assert len(validate(values).driveline.gears) == 2


def test_two_clutches_that_lock_the_same_planetary_are_accepted(example):
    values = example | {"driveline.clutches": ["c_high", "b_low", "c_rc"],
                        "clutches.c_rc.base": "ring", "clutches.c_rc.follower": "carrier",
                        "clutches.c_rc.initial.locked": True,
                        "clutches.c_high.initial.locked": True}
    assert len(validate(values).driveline.clutches) == 3


def test_a_locked_clutch_against_a_gear_and_the_planetary_quotes_the_ratio_they_fix(example):
    values = example | {"driveline.gears": ["g1"], "gears.g1.base": "sun",
                        "gears.g1.follower": "carrier", "gears.g1.ratio": 2.0,
                        "clutches.c_high.initial.locked": True}
    error = refusal(values)
    assert error.name == "clutches.c_high.initial.locked"
    # sun = 2 carrier and sun + 1.5 ring = 2.5 carrier: ring = carrier / 3, sun / ring = 6.
    fixed = float(re.search(r"fix sun / ring at (\S+), not 1", str(error)).group(1))
    assert fixed == pytest.approx(6.0, rel=1e-12)


def test_a_locked_clutch_that_stops_a_third_shaft_names_it():
    # x + 1.5 a = 2.5 c with c = 0.6 b: x = 1.5 (b - a), at rest once a = b.
    values = {"driveline.shafts": ["x", "a", "c", "b"], "driveline.planetaries": ["p"],
              "driveline.gears": ["g"], "driveline.clutches": ["k"],
              **{f"shafts.{shaft}.inertia": 0.1 for shaft in "xacb"},
              "planetaries.p.sun": "x", "planetaries.p.ring": "a", "planetaries.p.carrier": "c",
              "planetaries.p.ratio": 1.5, "gears.g.base": "c", "gears.g.follower": "b",
              "gears.g.ratio": 0.6, "clutches.k.base": "a", "clutches.k.follower": "b"}
    assert validate(values).driveline.planetaries[0].sun == "x"
    error = refusal(values | {"clutches.k.initial.locked": True})
    assert error.name == "clutches.k.initial.locked"
    assert "it holds x at rest, and nothing joins them to ground" in str(error)


# a -> b -> c twice over, with ratios whose products disagree (1.21 against 1.25).
DISAGREEING_LOOP = {
    "driveline.shafts": ["a", "b", "c"], "driveline.gears": ["g1", "g2", "g3"],
    **{f"shafts.{shaft}.inertia": 0.1 for shaft in "abc"},
    "gears.g1.base": "a", "gears.g1.follower": "b", "gears.g1.ratio": 1.1,
    "gears.g2.base": "b", "gears.g2.follower": "c", "gears.g2.ratio": 1.1,
    "gears.g3.base": "a", "gears.g3.follower": "c", "gears.g3.ratio": 1.25,
}


@pytest.mark.parametrize("name", ["g0", "g9"])
def test_a_disagreeing_loop_that_a_gear_to_ground_holds_is_accepted_whatever_its_name(name):
    values = DISAGREEING_LOOP | {
        "driveline.gears": ["g1", "g2", "g3", name], f"gears.{name}.base": "c",
        f"gears.{name}.follower": GROUND, f"gears.{name}.ratio": 2.0}
    assert len(validate(values).driveline.gears) == 4


def test_a_disagreeing_loop_that_only_a_locked_brake_holds_is_refused():
    # The brake may open; the gears stay.
    values = DISAGREEING_LOOP | {"driveline.clutches": ["brake"], "clutches.brake.base": "c",
                                 "clutches.brake.follower": GROUND,
                                 "clutches.brake.initial.locked": True}
    error = refusal(values)
    assert error.name == "gears.g3.ratio"
    assert "ratios disagree" in str(error)


# Initial speeds.

def test_initial_speeds_off_the_planetary_are_refused_quoting_them(example):
    error = refusal(at_speeds(example, sun=10.0, carrier=4.0 * (1 + 1e-8)))
    assert error.name == "planetaries.p1.ratio"
    assert "initial speeds disagree" in str(error) and "sun (sun) 10.0 rad/s" in str(error)


def test_initial_speeds_on_the_planetary_within_the_tolerance_are_accepted(example):
    # Ring at rest: carrier = sun / (1 + ratio).
    values = at_speeds(example, sun=10.0, carrier=4.0 * (1 + 1e-10))
    assert validate(values).driveline.shafts[2].initial_speed_rad_s == 4.0 * (1 + 1e-10)


def test_a_shaft_a_brake_holds_at_start_must_start_at_rest(example):
    values = at_speeds(example, sun=3.0, ring=3.0, carrier=3.0)
    assert validate(values).driveline.shafts[1].initial_speed_rad_s == 3.0
    error = refusal(values | {"clutches.b_low.initial.locked": True})
    assert error.name == "shafts.ring.initial_speed"
    assert "must be 0 when brake 'b_low' starts locked" in str(error)


def test_a_shaft_geared_to_ground_must_start_at_rest(example):
    values = at_speeds(example, wheel=1.0) | {
        "driveline.gears": ["g"], "gears.g.base": "wheel", "gears.g.follower": GROUND,
        "gears.g.ratio": 2.0}
    error = refusal(values)
    assert error.name == "gears.g.ratio"
    assert "wheel 1.0 rad/s, ground 0.0 rad/s" in str(error)


# The spring network's highest natural frequency.

def test_the_frequency_of_a_spring_between_two_shafts_is_the_closed_form():
    stiffness = 1234.5
    driveline = validate(two_shafts_on_a_spring(stiffness)).driveline
    closed_form_hz = math.sqrt(2.0 * stiffness / 1.0) / (2.0 * math.pi)
    assert highest_spring_frequency_hz(driveline) == pytest.approx(closed_form_hz, rel=1e-12)


def test_the_frequency_of_a_spring_to_ground_is_the_closed_form():
    values = two_shafts_on_a_spring(500.0) | {"springs.s.base": GROUND,
                                              "driveline.springs": ["s", "t"],
                                              "springs.t.base": GROUND,
                                              "springs.t.follower": "a",
                                              "springs.t.stiffness": 500.0,
                                              "shafts.b.inertia": 2.0}
    # Two independent oscillators: b on 500 N m/rad (J 2), a on 500 N m/rad (J 1).
    closed_form_hz = math.sqrt(500.0 / 1.0) / (2.0 * math.pi)
    assert highest_spring_frequency_hz(validate(values).driveline) == pytest.approx(
        closed_form_hz, rel=1e-12)


BOUND_STIFFNESS = (2.0 * math.pi * STEP_RATE_HZ / 20) ** 2 / 2.0  # f = step_rate / 20


def test_a_spring_just_below_the_step_rate_bound_is_accepted():
    assert validate(two_shafts_on_a_spring(BOUND_STIFFNESS * (1 - 1e-6))).driveline.springs


def test_a_spring_just_above_the_step_rate_bound_is_refused_saying_the_rate_it_needs():
    stiffness = BOUND_STIFFNESS * (1 + 1e-6)
    error = refusal(two_shafts_on_a_spring(stiffness))
    assert error.name == "springs.s.stiffness"
    frequency_hz = math.sqrt(2.0 * stiffness) / (2.0 * math.pi)
    assert "more than sim.step_rate / 20 (500 Hz)" in str(error)
    assert f"needs sim.step_rate >= {math.ceil(20 * frequency_hz)}" in str(error)
    assert validate(two_shafts_on_a_spring(stiffness) | {"sim.step_rate": 20000.0})


@pytest.mark.parametrize("stiff_to_ground", [True, False])
def test_the_refusal_names_the_spring_that_carries_the_top_mode(stiff_to_ground):
    # One spring far stiffer than the other: the top mode twists that one.
    stiff, soft = (1e7, 10.0) if stiff_to_ground else (10.0, 1e7)
    values = two_shafts_on_a_spring(soft) | {
        "driveline.springs": ["s", "t"], "springs.t.base": GROUND, "springs.t.follower": "a",
        "springs.t.stiffness": stiff}
    assert refusal(values).name == ("springs.t.stiffness" if stiff_to_ground
                                    else "springs.s.stiffness")


# Live changes.

@pytest.mark.parametrize("name, value", [
    ("springs.halfshaft.stiffness", 9000.0), ("springs.halfshaft.damping", 0.0),
    ("shafts.wheel.quadratic_drag", 0.5),
    ("clutches.c_high.one_way", False), ("springs.halfshaft.initial_twist", 0.0),
    ("planetaries.p1.ratio", 1.5)])
def test_a_live_change_of_a_live_value_or_a_restated_fixed_one_is_taken(example, name, value):
    changed = validate(example).replace({name: value})
    assert changed[name] == value


def test_a_live_stiffness_damping_and_drag_change_reaches_the_driveline(example):
    changed = validate(example).replace({"springs.halfshaft.stiffness": 9000.0,
                                         "springs.halfshaft.damping": 6.0,
                                         "shafts.wheel.quadratic_drag": 0.5})
    spring = changed.driveline.springs[0]
    assert (spring.stiffness_nm_rad, spring.damping_nm_s_rad) == (9000.0, 6.0)
    assert changed.driveline.shafts[3].quadratic_drag_nm_s2_rad2 == 0.5


@pytest.mark.parametrize("name, value", [
    ("planetaries.p1.ratio", 1.6), ("planetaries.p1.sun", "carrier"),
    ("springs.halfshaft.base", "sun"), ("springs.halfshaft.initial_twist", 0.1),
    ("clutches.c_high.one_way", True), ("clutches.b_low.follower", "carrier"),
    ("driveline.springs", [])])
def test_a_live_change_of_a_fixed_value_is_refused(example, name, value):
    with pytest.raises(ParameterError) as caught:
        validate(example).replace({name: value})
    assert caught.value.name == name and "fixed at start" in str(caught.value)


def test_a_live_stiffness_change_past_the_bound_is_refused(example):
    # carrier 0.05 and wheel 1.5 kg m^2: f = sqrt(k (1/0.05 + 1/1.5)) / (2 pi) > 500 Hz.
    stiffness = (2 * math.pi * 500.0) ** 2 / (1 / 0.05 + 1 / 1.5) * 1.001
    with pytest.raises(ParameterError) as caught:
        validate(example).replace({"springs.halfshaft.stiffness": stiffness})
    assert caught.value.name == "springs.halfshaft.stiffness"


def test_a_live_inertia_change_past_the_bound_is_refused_by_the_spring(example):
    params = validate(example)
    # k = 8000: 1 / J_carrier + 1 / 1.5 > (2 pi 500)^2 / 8000 = 1233.7 once J < 8.1e-4.
    assert params.replace({"shafts.carrier.inertia": 1e-3}).driveline.shafts[2].name
    with pytest.raises(ParameterError) as caught:
        params.replace({"shafts.carrier.inertia": 5e-4})
    assert caught.value.name == "springs.halfshaft.stiffness"
    assert "highest natural frequency" in str(caught.value)


def test_quadratic_drag_turned_on_live_in_a_driveline_of_rigid_groups_is_refused():
    # A clutch and a gear: the rigid-groups solver, which has no quadratic drag.
    params = validate({
        "driveline.shafts": ["a", "b", "c"], "driveline.clutches": ["c1"],
        "driveline.gears": ["g1"], "shafts.a.inertia": 0.1, "shafts.b.inertia": 0.1,
        "shafts.c.inertia": 0.1, "clutches.c1.base": "a", "clutches.c1.follower": "b",
        "gears.g1.base": "b", "gears.g1.follower": "c", "gears.g1.ratio": 2.0})
    assert not params.driveline.needs_general_solver
    with pytest.raises(ParameterError) as caught:
        params.replace({"shafts.c.quadratic_drag": 0.1})
    assert caught.value.name == "shafts.c.quadratic_drag"
    assert "in the file" in str(caught.value)
    assert params.replace({"shafts.c.damping": 0.1})["shafts.c.damping"] == 0.1


@pytest.mark.parametrize("name, graph", [
    ("planetaries.p1.sun", True), ("planetaries.p1.ratio", True),
    ("springs.s.base", True), ("springs.s.initial_twist", True),
    ("clutches.c.one_way", True), ("springs.s.stiffness", False),
    ("springs.s.damping", False), ("shafts.a.quadratic_drag", False),
    ("clutches.c.initial.locked", False)])
def test_the_graph_names_are_the_fixed_ones(name, graph):
    assert is_graph_name(name) is graph


# As ROS parameters.

class _DeclaringNode:
    def __init__(self):
        self.declared = {}

    def declare_parameter(self, name, value, descriptor):
        self.declared[name] = descriptor.read_only


def test_the_node_declares_the_live_fields_settable_and_the_fixed_ones_read_only(example):
    from msg_adapters.ros_parameters import declare_driveline

    node = _DeclaringNode()
    given = without_section(example, "springs.halfshaft.damping")
    declare_driveline(node, given)
    assert node.declared["springs.halfshaft.damping"] is False  # not given, still settable
    assert node.declared["springs.halfshaft.stiffness"] is False
    assert node.declared["shafts.ring.quadratic_drag"] is False
    assert node.declared["springs.halfshaft.initial_twist"] is True
    assert node.declared["planetaries.p1.ratio"] is True
    assert node.declared["clutches.b_low.follower"] is True


def test_a_single_clutch_plant_never_loads_numpy():
    program = ("import sys; from clutch_sim.config.parameters import validate; "
               "validate({}); print('numpy' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", program], cwd=ROOT, capture_output=True,
                            text=True, check=True, timeout=60)
    assert result.stdout.strip() == "False"
