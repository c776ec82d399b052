"""Conserving-port shift linkage: travel, contact force, stops, direction."""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.plant import ClutchPlant, Inputs

BASE = {"geometry.shift_linkage_control": "conserving_port"}


def plant_with(**values) -> ClutchPlant:
    return ClutchPlant(validate({**BASE, **values}))


def test_free_travel_matches_the_viscous_closed_form_until_contact():
    mass, friction, force, gap = 0.5, 100.0, 20.0, 0.002
    plant = plant_with(**{"shift_linkage.viscous_friction": friction,
                          "shift_linkage.clearance": gap})
    plant.set_inputs(Inputs(shift_force_n=force))
    plant.advance(100)  # 10 ms: before the ring is met
    t = plant.time_s
    expected = force / friction * (t - mass / friction * (1 - math.exp(-friction * t / mass)))
    assert expected < gap
    assert plant.sample().shift_position_m == pytest.approx(expected, rel=5e-3)  # first order
    assert plant.sample().normal_force_n == 0.0


def test_steady_contact_force_equals_the_shift_force_and_position_is_gap_plus_deflection():
    stiffness, force, gap = 1.0e6, 800.0, 0.002
    plant = plant_with(**{"shift_linkage.stop_stiffness": stiffness,
                          "shift_linkage.clearance": gap})
    plant.set_inputs(Inputs(shift_force_n=force))
    plant.advance(20000)
    sample = plant.sample()
    assert sample.normal_force_n == pytest.approx(force, rel=1e-6)
    assert sample.shift_position_m == pytest.approx(gap + force / stiffness, rel=1e-6)
    assert sample.engaged


def test_positive_disengage_direction_mirrors_the_travel():
    plant = plant_with(**{"shift_linkage.disengage_direction": "positive"})
    plant.set_inputs(Inputs(shift_force_n=-800.0))
    plant.advance(20000)
    sample = plant.sample()
    assert sample.shift_position_m == pytest.approx(-(0.002 + 800.0 / 1.0e6), rel=1e-6)
    assert sample.normal_force_n == pytest.approx(800.0, rel=1e-6)


def test_back_stop_holds_the_linkage_and_never_pulls_the_ring():
    plant = plant_with()
    plant.set_inputs(Inputs(shift_force_n=-500.0))
    plant.advance(20000)
    sample = plant.sample()
    assert sample.shift_position_m == pytest.approx(-500.0 / 1.0e6, rel=1e-6)
    assert sample.normal_force_n == 0.0


def test_without_back_stop_the_linkage_keeps_moving_back():
    plant = plant_with(**{"shift_linkage.back_stop": False})
    plant.set_inputs(Inputs(shift_force_n=-500.0))
    plant.advance(10000)
    # terminal speed F / c = 5 m/s after the short transient
    assert plant.sample().shift_position_m < -4.0


def test_shift_force_engages_and_locks_the_clutch():
    plant = plant_with(**{"initial.base_speed": 100.0})
    plant.set_inputs(Inputs(shift_force_n=1500.0))
    plant.advance(5000)
    assert plant.locked
    assert plant.base_speed_rad_s == pytest.approx(100.0 * 0.1 / 0.3, rel=1e-12)


def test_normal_force_command_is_ignored_in_conserving_port_mode():
    plant = plant_with(**{"initial.base_speed": 100.0})
    plant.set_inputs(Inputs(normal_force_n=1500.0))
    plant.advance(1000)
    assert plant.sample().normal_force_n == 0.0 and not plant.locked
