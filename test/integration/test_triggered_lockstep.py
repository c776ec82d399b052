"""The triggered lockstep mode through a real node: the controller's own command drives
time, so a closed loop is deterministic however the two processes are scheduled."""

import time

import pytest

from clutch_sim.config.parameters import validate
from clutch_sim.run.session import Session
from clutch_sim.sim_time import to_ns

START = {"initial.base_speed": 200.0, "plant.drive_torque": 5.0}
PERIODS = 250


def slip_law(slip_rad_s: float, time_s: float) -> float:
    """A stand-in controller: a force that grows with time and with the slip left, so every
    command depends on the state it answers."""
    return min(6000.0, 60000.0 * time_s + 10.0 * abs(slip_rad_s))


def _triggered_node(lockstep_node, *ros_args: str):
    overrides = [arg for name, value in START.items() for arg in ("-p", f"{name}:={value}")]
    return lockstep_node(*overrides, *ros_args, mode="triggered")


def _closed_loop(controller, periods: int = PERIODS, command: str = "normal_force"):
    """Answer every joint_states with one command computed from it; the states received."""
    states = controller.received["joint_states"]
    controller.spin_until(lambda: states, 20.0, "the state at t = 0, published at start")
    answered = len(states)
    for period in range(periods):
        joints = states[-1]
        force_n = slip_law(joints.velocity[1] - joints.velocity[0], _stamp_ns(joints) / 1e9)
        controller.publish(command, force_n)
        controller.spin_until(lambda n=period: len(states) > answered + n, 20.0,
                              f"the state after trigger {period + 1}")
    return [(_stamp_ns(j), *j.velocity, *j.effort) for j in states[answered - 1:]]


def _stamp_ns(joints) -> int:
    return joints.header.stamp.sec * 1_000_000_000 + joints.header.stamp.nanosec


def _headless_closed_loop(periods: int = PERIODS):
    """The same loop in-process: each command applied before the advance it triggers."""
    session = Session(validate(START))
    sample = session.tick().sample
    rows = [(to_ns(sample.time_s), sample.base_speed_rad_s, sample.follower_speed_rad_s,
             -sample.clutch_torque_nm, sample.clutch_torque_nm)]
    for _ in range(periods):
        session.receive("normal_force", slip_law(sample.slip_rad_s,
                                                 to_ns(sample.time_s) / 1e9))
        sample = session.tick(commands_first=True).sample
        rows.append((to_ns(sample.time_s), sample.base_speed_rad_s, sample.follower_speed_rad_s,
                     -sample.clutch_torque_nm, sample.clutch_torque_nm))
    return rows


def test_a_closed_loop_is_bit_identical_to_the_same_loop_in_process(lockstep_node):
    controller, _ = _triggered_node(lockstep_node)
    rows = _closed_loop(controller)
    assert len(rows) == PERIODS + 1
    assert [row[0] for row in rows] == [k * 1_000_000 for k in range(PERIODS + 1)]
    assert rows == _headless_closed_loop()
    assert rows[-1][1] == rows[-1][2]  # the loop locked the clutch


def test_closed_loops_repeat_bit_for_bit(lockstep_node):
    first, _ = _triggered_node(lockstep_node)
    second, _ = _triggered_node(lockstep_node)
    assert _closed_loop(first, 40) == _closed_loop(second, 40)


def test_a_subscriber_that_joins_late_gets_the_state_awaiting_an_answer(lockstep_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    controller, _ = _triggered_node(lockstep_node)
    states = controller.received["joint_states"]
    controller.spin_until(lambda: states, 20.0, "the state at t = 0")
    late = []
    controller.node.create_subscription(JointState, "/clutch/joint_states", late.append,
                                        QoSProfile(depth=10,
                                                   reliability=ReliabilityPolicy.RELIABLE,
                                                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    controller.spin_until(lambda: late, 20.0, "the last state, for the late subscriber")
    settle_until = time.monotonic() + 0.5
    controller.spin_until(lambda: time.monotonic() > settle_until, 2.0, "half a second")
    assert [_stamp_ns(j) for j in late] == [0]  # that one only: depth 1
    controller.publish("normal_force", 100.0)
    controller.spin_until(lambda: len(late) == 2, 20.0, "the next state")
    assert _stamp_ns(late[-1]) == 1_000_000


def test_other_commands_wait_for_the_trigger_and_act_from_its_period(lockstep_node):
    controller, _ = _triggered_node(lockstep_node)
    states = controller.received["joint_states"]
    controller.spin_until(lambda: states, 20.0, "the state at t = 0")
    controller.publish("drive_torque", 50.0)  # not the trigger: nothing advances
    quiet_until = time.monotonic() + 0.5
    controller.spin_until(lambda: time.monotonic() > quiet_until, 2.0, "half a second")
    assert len(states) == 1
    controller.publish("normal_force", 0.0)
    controller.spin_until(lambda: len(states) == 2, 20.0, "the state after the trigger")
    # The base gained 50 N m over the period from its start: w = 200 + 50 * 1 ms / 0.1.
    assert states[-1].velocity[0] == pytest.approx(200.0 + (50.0 - 0.0) * 1e-3 / 0.1,
                                                   rel=1e-9)


def test_step_is_refused_and_joint_commands_can_trigger(lockstep_node):
    controller, _ = _triggered_node(lockstep_node, "-p", "sim.trigger_topic:=joint_commands")
    response = controller.call("step")
    assert not response.success and "triggered" in response.message
    states = controller.received["joint_states"]
    controller.spin_until(lambda: states, 20.0, "the state at t = 0")
    controller.publish_joint_commands(("clutch_actuator",), (700.0,))
    forces = controller.received["applied_normal_force"]
    controller.spin_until(lambda: len(forces) == 2, 20.0, "the force after the trigger")
    assert controller.received["applied_normal_force"][-1].data == 700.0


def test_a_trigger_topic_that_is_no_command_is_refused_at_start():
    from support import NodeProcess, unique_domain_id

    process = NodeProcess(unique_domain_id(), ["-p", "sim.mode:=triggered", "-p",
                                               "sim.trigger_topic:=slip"])
    assert process.finish(20.0) == 2
    assert "sim.trigger_topic" in process.output()[1]
    assert "must be a command topic of this plant" in process.output()[1]


def test_a_triggered_run_re_simulates_bit_for_bit(lockstep_node, tmp_path):
    from clutch_sim.analysis.recorded_run import load_run
    from clutch_sim.analysis.resimulate import resimulate

    bag = tmp_path / "bag"
    controller, process = _triggered_node(lockstep_node, "-p", "record.enabled:=true", "-p",
                                          f"record.path:={bag}")
    _closed_loop(controller, 60)
    controller.call("reset")  # an event too: applied at the next trigger, before it advances
    _closed_loop(controller, 20)
    controller.close()
    process.stop()
    run = load_run(bag)
    assert run.info["mode"] == "triggered"
    comparison = resimulate(run)
    assert comparison.ticks == 81
    assert comparison.largest == 0.0, comparison.format()
