"""The tick path shared by node, headless runner and re-simulation."""

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.model.tables import TableRangeError
from clutch_sim.run.session import Event, Session


def test_a_reset_recovers_a_plant_stopped_by_a_table_range_error():
    params = validate({"friction.model": "velocity", "friction.extrapolation": "error",
                       "friction.relative_velocity_vector": [0.0, 50.0, 100.0],
                       "friction.kinetic_coefficient_vector": [0.3, 0.28, 0.25],
                       "initial.base_speed": 90.0})
    session = Session(params)
    session.tick()
    session.receive("drive_torque", 200.0)  # spins the base out of the table
    session.tick()
    session.receive("normal_force", 100.0)
    with pytest.raises(TableRangeError, match="relative velocity"):
        for _ in range(100):
            session.tick()
    session.receive("load_torque", 1.0)
    session.request(Event("reset"))
    tick = session.tick(0)  # the stopped plant does not advance; the reset applies
    assert tick.sample.base_speed_rad_s == 90.0 and tick.events == [Event("reset")]
    assert tick.commands == [("load_torque", 1.0)]
    assert tick.sample.normal_force_n == 0.0  # commands start over after a reset


def test_a_reset_after_the_trigger_time_does_not_fire_the_fault_again():
    session = Session(validate({"faults.enabled": True, "faults.trigger": "time",
                                "faults.trigger_time": 0.01}))
    session.tick()
    for _ in range(20):
        tick = session.tick()
    assert tick.sample.faulted
    session.request(Event("reset"))
    assert not session.tick().sample.faulted
    assert not session.tick(10).sample.faulted


def test_reset_keeps_time_running():
    session = Session(validate({"initial.base_speed": 5.0}))
    session.tick()
    session.tick(7)
    session.request(Event("reset"))
    tick = session.tick()
    assert tick.time_s == pytest.approx(0.008)
    assert tick.sample.base_speed_rad_s == 5.0
