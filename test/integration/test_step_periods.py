"""~/step over many periods: one call advancing sim.periods_per_step publish periods gives
the states of as many one-period calls, publishing the last (or, with
sim.publish_every_period, every one)."""

from node_harness import sim_time

START = ("-p", "initial.base_speed:=200.0", "-p", "plant.drive_torque:=5.0")
PERIODS = 10


def _values(joints) -> tuple:
    return (*joints.position, *joints.velocity, *joints.effort)


def test_one_call_of_many_periods_equals_as_many_single_steps(lockstep_node):
    single, _ = lockstep_node(*START)
    batched, _ = lockstep_node(*START, "-p", f"sim.periods_per_step:={PERIODS}")
    for force_n in (800.0, 1500.0):  # a command applies after the first period of a call
        single.publish("normal_force", force_n)
        batched.publish("normal_force", force_n)
        for _ in range(PERIODS):
            expected = single.step()
        got = batched.step()
        assert sim_time(got) == sim_time(expected)
        assert _values(got["joint_states"]) == _values(expected["joint_states"])
        assert got["slip"].data == expected["slip"].data
    assert len(batched.received["joint_states"]) == 2  # only each call's last state
    assert sim_time(got) == 2 * PERIODS * 1e-3


def test_publish_every_period_publishes_each_periods_state(lockstep_node):
    single, _ = lockstep_node(*START)
    every, _ = lockstep_node(*START, "-p", f"sim.periods_per_step:={PERIODS}", "-p",
                             "sim.publish_every_period:=true")
    single.publish("normal_force", 900.0)
    every.publish("normal_force", 900.0)
    expected = [_values(single.step()["joint_states"]) for _ in range(PERIODS)]
    response = every.call("step")
    assert response.success and float(response.message) == PERIODS * 1e-3
    states = every.received["joint_states"]
    every.spin_until(lambda: len(states) == PERIODS, 20.0, f"{PERIODS} states")
    assert [_values(joints) for joints in states] == expected


def test_periods_per_step_changes_live(lockstep_node):
    from rcl_interfaces.msg import ParameterType, ParameterValue

    controller, _ = lockstep_node(*START)
    assert sim_time(controller.step()) == 1e-3
    result = controller.set_parameter("sim.periods_per_step", ParameterValue(
        type=ParameterType.PARAMETER_INTEGER, integer_value=25))
    assert result.successful, result.reason
    assert round(sim_time(controller.step()) * 1e3) == 26
    refused = controller.set_parameter("sim.periods_per_step", ParameterValue(
        type=ParameterType.PARAMETER_INTEGER, integer_value=0))
    assert not refused.successful and "sim.periods_per_step" in refused.reason
