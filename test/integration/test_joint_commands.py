"""ros2_control's commands through a real node: sensor_msgs/JointState on joint_commands,
laid out as topic_based_hardware_interfaces' JointStateTopicSystem writes it (stamped, every
joint of the system named, an effort for every joint with an effort command interface)."""

import math

import pytest
from test_driveline_node import dct_node  # noqa: F401  (a fixture)

from clutch_sim.analysis.recorded_run import load_run
from clutch_sim.analysis.resimulate import resimulate
from clutch_sim.bag.reader import read_bag
from node_harness import sim_time

JOINTS = ("base_shaft", "follower_shaft", "clutch_actuator")
EVERY_JOINT = "joints.effort_command_joints:=[base_shaft, follower_shaft, clutch_actuator]"
DRIVE_TORQUE_NM, LOAD_TORQUE_NM = 5.0, 2.0  # the node's defaults here, as -p overrides
START = ("-p", "initial.base_speed:=200.0", "-p", f"plant.drive_torque:={DRIVE_TORQUE_NM}",
         "-p", f"plant.load_torque:={LOAD_TORQUE_NM}")


def _values(state: dict) -> tuple:
    """Every number of a period's state, for bit-for-bit comparison."""
    joints = state["joint_states"]
    return (sim_time(state), *joints.position, *joints.velocity, *joints.effort,
            *(state[t].data for t in ("clutch_torque", "slip", "applied_normal_force",
                                      "power", "locked", "engaged")),
            state["temperature"].temperature)


def _engagement(controller, command) -> list[tuple]:
    """Apply `command(force_n)` in a ramp, then hold it, and step until 3 periods after the
    lock (a command holds until the next: only the ramp is published)."""
    states = []
    for period in range(400):
        if period <= 10:
            command(150.0 * period)
        states.append(_values(controller.step()))
        if states[-1][-3] and len(states) > 3 and states[-4][-3]:  # locked for 3 periods
            break
    return states


def _warnings(process, text: str) -> int:
    return process.output()[1].count(text)


def _inputs_status(controller) -> dict:
    for array in reversed(controller.diagnostics):
        for status in array.status:
            if status.name.endswith("inputs"):
                return {"level": status.level, "message": status.message,
                        **{kv.key: kv.value for kv in status.values}}
    return {}


def test_an_actuator_effort_engages_exactly_as_the_normal_force_topic(lockstep_node):
    """Same lock time, same floats: the plugin's layout with every joint's effort, the
    torques held at their defaults, is the same input as the Float64 topics."""
    by_topic, _ = lockstep_node(*START)
    float_run = _engagement(by_topic, lambda f: by_topic.publish("normal_force", f))
    by_joints, _ = lockstep_node(*START, "-p", EVERY_JOINT)
    joint_run = _engagement(by_joints, lambda f: by_joints.publish_joint_commands(
        JOINTS, (DRIVE_TORQUE_NM, -LOAD_TORQUE_NM, f)))
    assert float_run[-1][-3], "the Float64 run never locked"
    assert joint_run == float_run


def test_shaft_joint_efforts_are_drive_torque_and_the_negated_load_torque(lockstep_node):
    by_topic, _ = lockstep_node(*START)
    by_joints, _ = lockstep_node(*START, "-p", EVERY_JOINT)
    by_topic.publish("drive_torque", 30.0)
    by_topic.publish("load_torque", -12.5)  # a follower effort of +12.5 N m
    by_topic.publish("normal_force", 400.0)
    by_joints.publish_joint_commands(JOINTS, (30.0, 12.5, 400.0))
    for _ in range(20):
        expected, got = _values(by_topic.step()), _values(by_joints.step())
        assert got == expected
    assert expected[4] != expected[5]  # slipping: the torques showed in the speeds


def test_the_latest_command_wins_across_joint_commands_and_float64(lockstep_node):
    controller, _ = lockstep_node(*START)  # default: the actuator joint alone
    controller.publish_joint_commands(JOINTS, (700.0,))
    controller.publish("normal_force", 300.0)
    assert controller.step()["applied_normal_force"].data == 300.0
    controller.publish("normal_force", 900.0)
    controller.publish_joint_commands(JOINTS, (500.0,))
    assert controller.step()["applied_normal_force"].data == 500.0
    # A joint without an effort command interface keeps its Float64 command (the plugin
    # sends nothing for it): with the clutch open the base gains 40 N m x 1 ms / 0.1 kg m^2
    # per period, not the 5 N m default's share.
    controller.publish("drive_torque", 40.0)
    controller.publish_joint_commands(JOINTS, (0.0,))
    before = controller.step()["joint_states"].velocity[0]
    after = controller.step()["joint_states"].velocity[0]
    assert after - before == pytest.approx(40.0 * 1e-3 / 0.1, rel=1e-9)


def test_a_message_of_the_wrong_layout_is_refused_whole_counted_and_warned_once(
        lockstep_node):
    controller, process = lockstep_node(*START, "-p", EVERY_JOINT)
    controller.publish_joint_commands(JOINTS, (DRIVE_TORQUE_NM, -LOAD_TORQUE_NM, 600.0))
    controller.step()
    controller.publish_joint_commands(JOINTS, (DRIVE_TORQUE_NM, 900.0))  # 2 for 3 joints
    controller.publish_joint_commands(JOINTS, (DRIVE_TORQUE_NM, -LOAD_TORQUE_NM, 800.0),
                                      positions=(0.0, 0.0, 0.0))  # a position command
    controller.publish_joint_commands(JOINTS, (DRIVE_TORQUE_NM, -LOAD_TORQUE_NM, 800.0),
                                      velocities=(0.0, 0.0, 0.0))  # a velocity command
    controller.publish_joint_commands(JOINTS, ())
    state = controller.step()
    assert state["applied_normal_force"].data == 600.0  # nothing of the four applied

    def counted():
        status = _inputs_status(controller)
        return status.get("rejected.joint_commands") == "4" and status["level"] == b"\x01"
    controller.spin_until(counted, 10.0, "a WARN counting 4 refused joint_commands messages")
    assert "joint_commands" in _inputs_status(controller)["last_rejected"]
    controller.close()
    process.stop()
    assert _warnings(process, "joint_commands: message refused") == 1


def test_unknown_joints_are_ignored_with_one_warning(lockstep_node):
    controller, process = lockstep_node(*START)
    for force_n in (200.0, 250.0):
        controller.publish_joint_commands(("gripper", *JOINTS), (force_n,))
        assert controller.step()["applied_normal_force"].data == force_n
    controller.close()
    process.stop()
    assert _warnings(process, "ignoring 'gripper'") == 1


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e300])
def test_a_bad_effort_is_rejected_like_a_bad_float64_command(lockstep_node, bad, tmp_path):
    bag = tmp_path / "bag"
    controller, process = lockstep_node(*START, "-p", EVERY_JOINT, "-p",
                                        "record.enabled:=true", "-p", f"record.path:={bag}")
    controller.publish_joint_commands(JOINTS, (DRIVE_TORQUE_NM, -LOAD_TORQUE_NM, 600.0))
    controller.step()
    controller.publish_joint_commands(JOINTS, (bad, -LOAD_TORQUE_NM, 700.0))
    state = controller.step()
    # The good efforts of the message apply, the bad one is rejected and counted.
    assert state["applied_normal_force"].data == 700.0
    controller.spin_until(
        lambda: _inputs_status(controller).get("rejected.drive_torque") == "1", 10.0,
        "the rejected drive torque counted")
    controller.close()
    process.stop()
    recorded = read_bag(bag)
    commands = recorded.messages("/clutch/joint_commands")
    assert [list(m.message.name) for m in commands] == [list(JOINTS), list(JOINTS[1:])]
    assert all(math.isfinite(v) for m in commands for v in m.message.effort)
    assert load_run(bag).rejected_commands == {"drive_torque": 1}


def test_a_mixed_stream_re_simulates_bit_for_bit(lockstep_node, tmp_path):
    bag = tmp_path / "bag"
    controller, process = lockstep_node(*START, "-p", EVERY_JOINT, "-p",
                                        "record.enabled:=true", "-p", f"record.path:={bag}")
    for period in range(30):
        force_n = 50.0 * period
        if period % 3 == 0:
            controller.publish_joint_commands(JOINTS, (10.0, 4.0, force_n))
            controller.publish("normal_force", force_n + 7.0)  # later: it wins
        elif period % 3 == 1:
            controller.publish("drive_torque", 2.0)
            controller.publish_joint_commands(JOINTS, (8.0, -1.0, force_n))  # later: wins
        else:
            controller.publish_joint_commands(JOINTS, (8.0, -1.0, force_n), positions=(1, 2, 3))
        controller.step()
    controller.close()
    process.stop()
    run = load_run(bag)
    comparison = resimulate(run)
    assert comparison.ticks == 31
    assert comparison.largest == 0.0, comparison.format()
    # rosbags, an independent reader, decodes the recorded commands too.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == "/clutch/joint_commands"]
        efforts = [list(reader.deserialize(raw, c.msgtype).effort)
                   for c, _, raw in reader.messages(connections)]
    assert len(efforts) == 20 and efforts[0] == [10.0, 4.0, 0.0]  # the refused: not recorded
    # Reordering the commands of a period changes the result: the order was kept.
    applied = [tick.commands for tick in run.ticks if tick.commands]
    assert applied[0][-1] == ("normal_force", 7.0)
    assert applied[1][-1][0] == "joint_commands"


@pytest.mark.parametrize("disengage", ["negative", "positive"])
def test_the_actuator_joint_is_published_when_enabled(lockstep_node, disengage):
    controller, _ = lockstep_node(*START, "-p", "joints.publish_actuator:=true", "-p",
                                  "geometry.shift_linkage_control:=conserving_port", "-p",
                                  f"shift_linkage.disengage_direction:={disengage}")
    sign = 1.0 if disengage == "negative" else -1.0  # the engaging direction
    controller.publish("shift_force", sign * 500.0)
    states = [controller.step() for _ in range(30)]
    joints = [state["joint_states"] for state in states]
    assert list(joints[-1].name) == list(JOINTS)
    positions = [j.position[2] for j in joints]
    assert positions == [state["shift_position"].data for state in states]
    assert sign * positions[-1] > 0.002  # past the clearance, towards the ring
    # The velocity is the rate of that position, signed like it: moving towards the ring
    # in the first period under the force (applied at the first step's end; 500 N on
    # 0.5 kg: 2 mm of clearance in about 2 ms), and the settled body's rate at the end.
    assert sign * joints[1].velocity[2] > 0.0 and sign * positions[1] > 0.0
    assert joints[-1].velocity[2] == pytest.approx((positions[-1] - positions[-2]) / 1e-3,
                                                   abs=1e-4)
    assert [j.effort[2] for j in joints] == [s["applied_normal_force"].data for s in states]
    assert joints[-1].effort[2] > 0.0


def test_the_actuator_effort_commands_the_shift_force_of_a_conserving_port(lockstep_node):
    by_topic, _ = lockstep_node(*START, "-p",
                                "geometry.shift_linkage_control:=conserving_port")
    by_joints, _ = lockstep_node(*START, "-p",
                                 "geometry.shift_linkage_control:=conserving_port")
    by_topic.publish("shift_force", 800.0)
    by_joints.publish_joint_commands(JOINTS, (800.0,))
    for _ in range(40):
        assert _values(by_joints.step()) == _values(by_topic.step())


def test_a_driveline_takes_clutch_actuators_and_shaft_torques_by_name(dct_node):  # noqa: F811
    by_topic, _ = dct_node()
    by_joints, _ = dct_node("-p", "joints.effort_command_joints:=[c1, engine, c2]")
    by_topic.publish("c1/normal_force", 900.0)
    by_topic.publish("engine/torque", 120.0)
    names = ("engine", "odd", "even", "output", "c1", "c2")  # the plugin's joint order
    by_joints.publish_joint_commands(names, (120.0, 900.0, 0.0))
    for _ in range(30):
        expected, got = by_topic.step(), by_joints.step()
        assert list(got["joint_states"].velocity) == list(expected["joint_states"].velocity)
    assert got["c1/applied_normal_force"].data == 900.0
    assert got["c2/applied_normal_force"].data == 0.0
    assert len(set(got["joint_states"].velocity)) > 1  # the engine torque moved something
