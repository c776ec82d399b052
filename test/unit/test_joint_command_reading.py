"""Reading ros2_control's joint commands, and the session applying them with the Float64
commands in arrival order."""

import math

import pytest

from clutch_sim.config.parameters import ParameterError, validate
from clutch_sim.run.joint_commands import JointCommands, joint_inputs, read_joint_commands
from clutch_sim.run.session import Session
from support import CONFIG

JOINTS = ("base_shaft", "follower_shaft", "clutch_actuator")
EVERY = {"joints.effort_command_joints": list(JOINTS)}


def test_efforts_belong_to_the_listed_joints_in_the_messages_name_order():
    params = validate({"joints.effort_command_joints": ["clutch_actuator", "base_shaft"]})
    read = read_joint_commands(params, ("follower_shaft", "clutch_actuator", "base_shaft"),
                               (), (), (7.0, 3.0))
    assert read == JointCommands((("clutch_actuator", 7.0), ("base_shaft", 3.0)))


@pytest.mark.parametrize(("names", "positions", "efforts", "why"), [
    (JOINTS, (), (1.0, 2.0), "has 2 effort values for the 3 joints"),
    (JOINTS, (), (1.0, 2.0, 3.0, 4.0), "has 4 effort values for the 3 joints"),
    (JOINTS, (0.0, 0.0, 0.0), (1.0, 2.0, 3.0), "position or velocity"),
    (("arm", *JOINTS), (0.0, 0.0), (1.0, 2.0, 3.0), "position or velocity"),  # 2 for 1 other
    (("base_shaft", "base_shaft", "clutch_actuator"), (), (1.0, 2.0, 3.0), "twice"),
])
def test_a_message_of_another_layout_is_refused_whole(names, positions, efforts, why):
    read = read_joint_commands(validate(EVERY), names, positions, (), efforts)
    assert why in read.refusal and read.efforts == ()


def test_a_velocity_command_of_the_plants_joints_is_refused():
    read = read_joint_commands(validate(EVERY), JOINTS, (), (0.0,), (1.0, 2.0, 3.0))
    assert "position or velocity" in read.refusal and read.efforts == ()


def test_unknown_joints_are_reported_and_skipped_and_may_carry_positions():
    params = validate({})
    read = read_joint_commands(params, ("arm", "clutch_actuator"), (), (), (5.0,))
    assert read == JointCommands((("clutch_actuator", 5.0),), unknown=("arm",))
    # Another system's positions and velocities do not concern the plant.
    assert read_joint_commands(params, ("arm", "clutch_actuator"), (1.0,), (2.0,),
                               (5.0,)).efforts == (("clutch_actuator", 5.0),)


def test_another_systems_listed_joint_counts_in_the_layout_and_its_effort_is_skipped():
    params = validate({"joints.effort_command_joints": ["gripper", "clutch_actuator"]})
    read = read_joint_commands(params, ("clutch_actuator", "gripper"), (), (), (600.0, 9.0))
    assert read == JointCommands((("clutch_actuator", 600.0),), unknown=("gripper",))


def test_efforts_map_to_inputs_with_the_follower_torque_negated():
    params = validate(EVERY)
    plant = Session(params).plant
    efforts = (("clutch_actuator", 800.0), ("follower_shaft", 12.5), ("base_shaft", -3.0))
    assert joint_inputs(params, plant, efforts) == [
        ("normal_force", 800.0), ("load_torque", -12.5), ("drive_torque", -3.0)]
    conserving = validate({"geometry.shift_linkage_control": "conserving_port"})
    assert joint_inputs(conserving, Session(conserving).plant,
                        (("clutch_actuator", 9.0),)) == [("shift_force", 9.0)]


def test_a_driveline_has_an_actuator_joint_per_clutch_and_shaft_joints():
    from clutch_sim.config.params_file import load_params

    params = load_params(str(CONFIG / "drivelines" / "dct.yaml"))
    assert params["joints.effort_command_joints"] == ("c1", "c2")  # not given: actuators
    efforts = (("engine", 50.0), ("c2", 300.0))
    read = read_joint_commands(params, ("engine", "c1", "c2"), (), (), (300.0, 100.0))
    assert read.efforts == (("c1", 300.0), ("c2", 100.0))
    given = params.replace({"joints.effort_command_joints": ["engine", "c2"]})
    assert joint_inputs(given, Session(given).plant, efforts) == [
        ("engine/torque", 50.0), ("c2/normal_force", 300.0)]


@pytest.mark.parametrize(("values", "culprit"), [
    ({"joints.actuator_name": "base_shaft"}, "must differ"),
    ({"joints.effort_command_joints": ["base_shaft", "base_shaft"]}, "twice"),
    # [] is a valid list (an electromechanical clutch's joint takes a position instead).
    ({"joints.effort_command_joints": [""]}, "non-empty strings"),
])
def test_joint_parameters_that_break_a_rule_are_refused(values, culprit):
    with pytest.raises(ParameterError, match=culprit):
        validate(values)


def test_the_actuator_joint_follows_its_name_unless_listed():
    assert validate({"joints.actuator_name": "fork"})["joints.effort_command_joints"] == (
        "fork",)


def test_the_latest_of_either_topic_wins_and_bad_efforts_are_rejected_alone():
    session = Session(validate({**EVERY, "initial.base_speed": 100.0}))
    session.tick()
    session.receive("normal_force", 100.0)
    session.receive_joint_commands(JointCommands((("clutch_actuator", 200.0),
                                                  ("base_shaft", math.nan))))
    session.receive("drive_torque", 4.0)
    tick = session.tick()
    assert tick.sample.normal_force_n == 200.0
    assert tick.commands == [("normal_force", 100.0), ("normal_force", 200.0),
                             ("drive_torque", 4.0)]
    assert [message.efforts for message in tick.messages] == [(), (("clutch_actuator", 200.0),),
                                                              ()]
    assert [(name, reason) for name, _, reason in tick.rejected] == [
        ("drive_torque", "not finite")]
    session.receive_joint_commands(JointCommands(refusal="has 1 effort values"))
    tick = session.tick()
    assert tick.rejected == [("joint_commands", None, "has 1 effort values")]
    assert session.commands.health.rejected == {"drive_torque": 1, "joint_commands": 1}


def test_commands_first_holds_the_new_command_over_the_advance():
    """The triggered mode: the command of a period acts from its start. Over one period
    from rest the first order step gives the same slip change as a command applied one
    period earlier in the usual order."""
    params = validate({"initial.base_speed": 100.0})
    usual, first = Session(params), Session(params)
    usual.tick()
    first.tick()
    usual.receive("normal_force", 1000.0)
    usual.tick()  # applied at its end, t = 1 ms
    usual_after = usual.tick()  # held over [1, 2] ms
    first.receive("normal_force", 1000.0)
    first_after = first.tick(commands_first=True)  # held over [0, 1] ms
    assert first_after.time_s == 0.001 and first_after.commands == [("normal_force", 1000.0)]
    assert first_after.sample.slip_rad_s == pytest.approx(usual_after.sample.slip_rad_s,
                                                          rel=1e-12)
    assert first_after.sample.slip_rad_s != -100.0
