"""Commands in ros2_control's layout: one sensor_msgs/JointState per controller cycle.

topic_based_hardware_interfaces' JointStateTopicSystem names every joint of the system and
fills `effort` with the values of only the joints that have an effort command interface, in
joint order. `joints.effort_command_joints` says which joints those are, so the i-th effort
value belongs to the i-th of them in the message's name order. The plant is torque and force
driven: a message is refused whole when its efforts do not match that count, or when it
commands a position or velocity of one of the plant's joints (more such values than joints
of another system it names). A joint of another system may be listed: its effort is skipped.

An effort is a command like the Float64 ones (the same rules apply when a tick takes it): an
actuator joint's is its clutch's normal force, or shift force with a conserving-port linkage;
a shaft joint's is the torque applied to it along positive rotation (the single clutch's
follower: the negative of load_torque).
"""

from dataclasses import dataclass

from clutch_sim.config.joints import actuator_joints, shaft_joints

JOINT_COMMANDS_TOPIC = "joint_commands"


@dataclass(frozen=True)
class JointCommands:
    """What a message commands: (joint, effort) in message order, or why it is refused;
    `unknown`: names that are no joint of the plant (ignored)."""

    efforts: tuple[tuple[str, float], ...] = ()
    refusal: str = ""
    unknown: tuple[str, ...] = ()


def read_joint_commands(params, names, positions, velocities, efforts) -> JointCommands:
    """A JointState message's fields, laid out as JointStateTopicSystem writes them. Joints
    of another system in the message are skipped, their efforts too when listed."""
    plant_joints = (*shaft_joints(params), *actuator_joints(params))
    unknown = tuple(name for name in names if name not in plant_joints)
    if len(set(names)) < len(names):
        return JointCommands(refusal="names a joint twice", unknown=unknown)
    # More position or velocity values than other joints named: some are for the plant's.
    if max(len(positions), len(velocities)) > len(unknown):
        return JointCommands(refusal="commands a position or velocity of the plant's joints: "
                                     "it takes effort commands only", unknown=unknown)
    listed = set(params["joints.effort_command_joints"])
    commanded = [name for name in names if name in listed]
    if len(efforts) != len(commanded):
        return JointCommands(
            refusal=f"has {len(efforts)} effort values for the {len(commanded)} joints of "
                    "joints.effort_command_joints it names "
                    f"({', '.join(commanded) or 'none'})", unknown=unknown)
    return JointCommands(tuple((name, float(effort)) for name, effort
                               in zip(commanded, efforts, strict=True)
                               if name in plant_joints), unknown=unknown)


def joint_inputs(params, plant, efforts) -> list[tuple[str, float]]:
    """The plant inputs the (joint, effort) pairs command, in their order."""
    if params.driveline is None:
        torques = {params["joints.base_name"]: ("drive_torque", 1.0),
                   params["joints.follower_name"]: ("load_torque", -1.0)}
        actuator = params["joints.actuator_name"]
        return [(plant.actuator_command(), effort) if joint == actuator else
                (torques[joint][0], torques[joint][1] * effort) for joint, effort in efforts]
    clutches = set(actuator_joints(params))
    return [(plant.actuator_command(joint) if joint in clutches else f"{joint}/torque", effort)
            for joint, effort in efforts]
