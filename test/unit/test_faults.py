"""Each fault behaviour and each trigger."""

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.geometry import effective_radius_m
from clutch_sim.model.plant import ClutchPlant, Inputs

RADIUS_M = effective_radius_m(0.150, 0.100, 12.0)


def faulted_plant(behavior: str, trigger: str, **values) -> ClutchPlant:
    return ClutchPlant(validate({"faults.enabled": True, "faults.behavior": behavior,
                                 "faults.trigger": trigger, **values}))


def test_cannot_transmit_power_at_a_time_unlocks_and_stays_disengaged():
    plant = faulted_plant("cannot_transmit_power", "time", **{
        "faults.trigger_time": 0.2, "initial.locked": True})
    plant.set_inputs(Inputs(normal_force_n=1000.0, drive_torque_nm=10.0))
    plant.advance(1999)
    assert plant.locked and not plant.faults.active
    plant.advance(1)
    assert plant.faults.active and plant.faults.fired_at_s == [pytest.approx(0.2)]
    plant.advance(1)
    sample = plant.sample()
    assert not sample.locked and not sample.engaged and sample.faulted
    assert sample.clutch_torque_nm == 0.0
    follower_before = sample.follower_speed_rad_s
    plant.advance(1000)  # no torque reaches the follower any more
    assert plant.follower_speed_rad_s == follower_before
    assert plant.base_speed_rad_s > follower_before


def test_cannot_unlock_holds_a_locked_clutch_without_force_and_against_torque():
    plant = faulted_plant("cannot_unlock", "external", **{"initial.locked": True})
    plant.set_inputs(Inputs(normal_force_n=1000.0))
    assert plant.trigger_fault() == ""
    plant.set_inputs(Inputs(normal_force_n=0.0, drive_torque_nm=500.0, load_torque_nm=-500.0))
    plant.advance(1000)
    assert plant.locked
    sample = plant.sample()
    assert sample.base_speed_rad_s == sample.follower_speed_rad_s
    assert sample.clutch_torque_nm == pytest.approx((0.2 * 500.0 + 0.1 * -500.0) / 0.3)
    plant.reset_fault()
    plant.advance(1)
    assert not plant.locked


def test_cannot_unlock_fired_while_slipping_locks_at_the_next_zero_slip():
    jb, jf = 0.1, 0.2
    plant = faulted_plant("cannot_unlock", "external", **{"initial.base_speed": 100.0})
    plant.set_inputs(Inputs(normal_force_n=200.0))
    plant.advance(10)
    assert plant.trigger_fault() == ""
    # A drive torque far above the static limit: an unfaulted clutch would not lock.
    plant.set_inputs(Inputs(normal_force_n=200.0, drive_torque_nm=1000.0))
    slip_rate = -(1000.0 / jb) + 0.3 * 200.0 * RADIUS_M * (1 / jb + 1 / jf)
    assert slip_rate < 0  # the slip grows away from zero: no lock yet
    plant.advance(100)
    assert not plant.locked
    plant.set_inputs(Inputs(normal_force_n=200.0, drive_torque_nm=-1000.0))
    for _ in range(20000):
        plant.advance(1)
        if plant.locked:
            break
    assert plant.locked
    plant.advance(1000)
    assert plant.locked


def test_temperature_trigger_fires_when_the_clutch_rises_above_the_limit():
    plant = faulted_plant("cannot_transmit_power", "temperature", **{
        "faults.trigger_temperature": 310.0, "initial.base_speed": 200.0})
    plant.set_inputs(Inputs(normal_force_n=1500.0))
    crossing = None
    while not plant.faults.active and plant.time_s < 1.0:
        plant.advance(1)
        if crossing is None and plant.temperature_k > 310.0:
            crossing = plant.time_s
    assert crossing is not None
    assert plant.faults.fired_at_s == [crossing]
    assert plant.heat_j == pytest.approx(10.0 * 50.0, rel=0.02)


def test_time_trigger_fires_once_and_a_reset_keeps_it_cleared():
    plant = faulted_plant("cannot_unlock", "time", **{"faults.trigger_time": 0.01})
    plant.advance(200)
    assert plant.faults.active
    plant.reset_fault()
    plant.advance(200)
    assert not plant.faults.active and len(plant.faults.fired_at_s) == 1


def test_external_trigger_is_refused_when_faults_are_disabled():
    plant = ClutchPlant(validate({}))
    assert "faults.enabled" in plant.trigger_fault()
    assert not plant.faults.active


def test_external_trigger_refuses_an_active_fault():
    plant = faulted_plant("cannot_unlock", "external")
    assert plant.trigger_fault() == ""
    assert "already" in plant.trigger_fault()
