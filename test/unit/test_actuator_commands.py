"""An actuator model's commands as the runner and the session take them: limits from the
clutch's own parameters, the normal force refused by name, a scenario refused before it runs,
a command timeout's fallback delayed like any command."""

import math

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.run.commands import command_limits, command_refusals
from clutch_sim.run.scenario import ScenarioError, check_limits, parse_scenario
from clutch_sim.run.session import Session

HYDRAULIC = {"actuator.model": "hydraulic"}
DCT_HYDRAULIC = {
    "driveline.shafts": ["engine", "odd", "output"], "driveline.clutches": ["c1"],
    "driveline.gears": ["g1"],
    "shafts.engine.inertia": 0.2, "shafts.odd.inertia": 0.02, "shafts.output.inertia": 1.5,
    "clutches.c1.base": "engine", "clutches.c1.follower": "odd",
    "clutches.c1.actuator.model": "hydraulic",
    "clutches.c1.actuator.hydraulic.max_pressure": 2.0e6,
    "gears.g1.base": "odd", "gears.g1.follower": "output", "gears.g1.ratio": 3.5}


def scenario(inputs: dict):
    return parse_scenario({"duration": 0.1, "inputs": inputs}, "scenario 'test'")


def test_a_driveline_clutchs_pressure_is_bounded_by_its_own_max_pressure():
    params = validate(DCT_HYDRAULIC)
    assert command_limits(params)["c1/pressure_command"] == 2.0e6
    assert "c1/normal_force" in command_refusals(params)
    assert "c1/pressure_command" in command_refusals(params)["c1/normal_force"]
    with pytest.raises(ScenarioError, match=r"inputs.c1/pressure_command .*2\.1e\+06.*"
                                            r"actuator.hydraulic.max_pressure"):
        check_limits(scenario({"c1/pressure_command": [[0.0, 0.0], [0.05, 2.1e6]]}), params)


def test_a_scenario_beyond_max_pressure_or_giving_the_normal_force_is_refused():
    params = validate(HYDRAULIC)
    with pytest.raises(ScenarioError, match="actuator.hydraulic.max_pressure"):
        check_limits(scenario({"pressure_command": {"step": {"height": 3.5e6}}}), params)
    with pytest.raises(ScenarioError, match="inputs.normal_force: .*pressure_command instead"):
        check_limits(scenario({"normal_force": [[0.0, 100.0]]}), params)
    servo = validate({"actuator.model": "electromechanical"})
    with pytest.raises(ScenarioError, match="actuator.electromechanical.max_travel"):
        check_limits(scenario({"position_command": [[0.0, 0.0], [0.1, 0.0061]]}), servo)
    check_limits(scenario({"position_command": [[0.0, -1.0e-3], [0.1, 0.006]]}), servo)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -3.5e6, 3.5e6])
def test_a_bad_pressure_is_rejected_and_the_last_good_one_kept(bad):
    session = Session(validate(HYDRAULIC))
    session.receive("pressure_command", 8.0e5)
    session.tick()
    session.receive("pressure_command", bad)
    tick = session.tick()
    assert [name for name, _, _ in tick.rejected] == ["pressure_command"]
    assert session.commands.health.rejected == {"pressure_command": 1}
    assert session.plant.inputs.actuator_command == 8.0e5


def test_a_command_timeouts_fallback_reaches_the_valve_after_the_dead_time():
    tau_v_s, dead_s, timeout_s, pressure_pa = 0.02, 0.005, 0.05, 8.0e5
    session = Session(validate({**HYDRAULIC, "sim.command_timeout": timeout_s}))
    session.receive("pressure_command", pressure_pa)
    session.tick()  # t = 0: applied, the valve sees it from t = dead_s
    valve = {}
    for _ in range(70):
        tick = session.tick()
        valve[round(tick.time_s * 1000)] = session.plant.actuator.valve_pressure_pa
    # Stale after 0.05 s: the tick at 0.051 s falls back to 0 Pa, which the valve sees from
    # 0.056 s; up to then the step response, after it the decay from there.
    rise = pressure_pa * -math.expm1(-(0.056 - dead_s) / tau_v_s)
    assert session.commands.health.timeouts == {"pressure_command": 1}
    assert valve[56] == pytest.approx(rise, rel=1e-9)
    assert valve[60] == pytest.approx(rise * math.exp(-0.004 / tau_v_s), rel=1e-9)
    assert valve[55] < valve[56]  # still rising over the dead time after the fallback
