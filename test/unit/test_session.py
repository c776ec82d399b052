"""The tick path shared by node, headless runner and re-simulation."""

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.config.params_file import load_params
from clutch_sim.run.session import Event, Session


def test_a_table_range_error_stops_the_session_until_a_reset():
    params = validate({"friction.model": "velocity", "friction.extrapolation": "error",
                       "friction.relative_velocity_vector": [0.0, 50.0, 100.0],
                       "friction.kinetic_coefficient_vector": [0.3, 0.28, 0.25],
                       "initial.base_speed": 90.0})
    session = Session(params)
    session.tick()
    session.receive("drive_torque", 200.0)  # spins the base out of the table
    session.tick()
    session.receive("normal_force", 100.0)
    ticks = [session.tick() for _ in range(100)]
    stopping = next(i for i, tick in enumerate(ticks) if tick.stop)
    assert "relative velocity" in ticks[stopping].stop
    assert ticks[stopping].stop == session.stopped_reason
    assert all(not tick.stop for tick in ticks[stopping + 1:])  # said once, at the stop
    # The last finite state is held, stamped with the time that keeps running.
    held = [tick.sample for tick in ticks[stopping - 1:]]
    assert all(s._replace(time_s=0.0) == held[0]._replace(time_s=0.0) for s in held)
    assert [s.time_s for s in held] == [t.time_s for t in ticks[stopping - 1:]]
    assert ticks[-1].time_s == pytest.approx(101 * session.period_s, abs=1e-12)
    session.receive("load_torque", 1.0)
    session.request(Event("reset"))
    tick = session.tick()
    assert not session.stopped_reason and not tick.stop
    assert tick.sample.base_speed_rad_s == 90.0 and tick.events == [Event("reset")]
    assert tick.commands == [("load_torque", 1.0)]
    assert tick.sample.normal_force_n == 0.0  # commands start over after a reset
    assert tick.time_s == pytest.approx(102 * session.period_s, abs=1e-12)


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


def test_commands_beyond_their_limits_are_rejected_like_non_finite_ones():
    session = Session(validate({"limits.max_force": 1000.0, "limits.max_torque": 50.0}))
    session.tick()
    session.receive("normal_force", 600.0)
    session.tick()
    for name, value in (("normal_force", 1000.5), ("drive_torque", -50.5),
                        ("load_torque", float("nan")), ("normal_force", -1000.0)):
        session.receive(name, value)
    tick = session.tick()
    assert tick.commands == [("normal_force", -1000.0)]  # at the limit: accepted
    assert [(name, reason) for name, _, reason in tick.rejected] == [
        ("normal_force", "beyond limits.max_force (1000 N)"),
        ("drive_torque", "beyond limits.max_torque (50 N m)"),
        ("load_torque", "not finite")]
    assert session.commands.health.rejected == {"normal_force": 1, "drive_torque": 1,
                                                "load_torque": 1}
    assert session.commands.health.last_rejection == "load_torque = nan (not finite)"
    # A live change of the limit applies to the commands of the same tick.
    session.request(Event("parameters", {"limits.max_force": 2000.0}))
    session.receive("normal_force", 1500.0)
    assert session.tick().sample.normal_force_n == 1500.0


def test_a_sample_with_a_non_finite_output_is_refused_by_name():
    from clutch_sim.model.stop import StateLimitError
    from clutch_sim.run.session import _checked

    session = Session(validate({}))
    sample = session.last_sample
    assert _checked(sample, session.plant) is sample
    with pytest.raises(StateLimitError, match="output clutch_torque_nm is nan"):
        _checked(sample._replace(clutch_torque_nm=float("nan")), session.plant)


def test_a_driveline_sample_with_a_non_finite_output_is_refused_by_name():
    from clutch_sim.model.stop import StateLimitError
    from clutch_sim.run.session import _checked

    session = Session(validate({
        "driveline.shafts": ["a", "b", "c"], "driveline.clutches": ["c1", "c2"],
        "shafts.a.inertia": 0.1, "shafts.b.inertia": 0.1, "shafts.c.inertia": 0.1,
        "clutches.c1.base": "a", "clutches.c1.follower": "b",
        "clutches.c2.base": "b", "clutches.c2.follower": "c"}))
    sample = session.last_sample
    assert _checked(sample, session.plant) is sample
    broken = sample._replace(clutches=(sample.clutches[0],
                                       sample.clutches[1]._replace(power_w=float("inf"))))
    with pytest.raises(StateLimitError, match="output c2.power_w is inf"):
        _checked(broken, session.plant)


def test_a_tick_of_several_periods_samples_each_boundary_when_states_are_impaired():
    """Delayed and held impaired values need every period's sample: a five-period tick of
    such a session carries the four boundaries before its own, each the sample a
    period-by-period session has there (inputs held, nothing applied); without state
    impairments it carries none."""
    impaired = load_params(None, {"initial.base_speed": 150.0,
                                  "impairments.names": ["torque"],
                                  "impairments.torque.topic": "clutch_torque",
                                  "impairments.torque.delay": 0.003})
    plain = load_params(None, {"initial.base_speed": 150.0})
    by_period, batched, unimpaired = Session(impaired), Session(impaired), Session(plain)
    for session in (by_period, batched, unimpaired):
        session.tick()
        session.receive("normal_force", 400.0)
        session.tick()
    singles = [by_period.tick().sample for _ in range(5)]
    tick = batched.tick(5)
    assert [earlier.sample for earlier in tick.earlier_periods] == singles[:4]
    assert [earlier.periods for earlier in tick.earlier_periods] == [1] * 4
    assert tick.sample == singles[4]
    plain_tick = unimpaired.tick(5)
    assert plain_tick.earlier_periods == () and plain_tick.sample == singles[4]
