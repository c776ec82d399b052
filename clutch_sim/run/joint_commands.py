"""Commands in ros2_control's layout: one sensor_msgs/JointState per controller cycle.

topic_based_hardware_interfaces' JointStateTopicSystem names every joint of the system and
fills `effort` with the values of only the joints that have an effort command interface, in
joint order, and `position` likewise. `joints.effort_command_joints` says which joints those
are, so the i-th effort value belongs to the i-th of them in the message's name order;
`joints.position_command_joints` the same for positions. The plant is torque and force
driven but for an electromechanical actuator's travel: a message is refused whole when its
efforts (or, with position command joints, its positions) do not match that count, or when
it commands a position (without position command joints) or a velocity of one of the
plant's joints (more such values than joints of another system it names). A joint of
another system may be listed: its value is skipped.

An effort is a command like the Float64 ones (the same rules apply when a tick takes it): an
actuator joint's is its clutch's normal force, shift force with a conserving-port linkage,
or pressure with a hydraulic actuator (Pa); a shaft joint's is the torque applied to it along
positive rotation (the single clutch's follower: the negative of load_torque). A position is
an electromechanical actuator's travel command (m).
"""

from dataclasses import dataclass

from clutch_sim.config.joints import actuator_joints, plant_joints

JOINT_COMMANDS_TOPIC = "joint_commands"


@dataclass(frozen=True)
class JointCommands:
    """What a message commands: (joint, effort) in message order, or why it is refused;
    `unknown`: names that are no joint of the plant (ignored)."""

    efforts: tuple[tuple[str, float], ...] = ()
    refusal: str = ""
    unknown: tuple[str, ...] = ()
    positions: tuple[tuple[str, float], ...] = ()  # (joint, position) likewise

    @property
    def values(self) -> tuple[tuple[str, float], ...]:
        """Every (joint, value) it commands: the efforts, then the positions."""
        return self.efforts + self.positions


def read_joint_commands(params, names, positions, velocities, efforts) -> JointCommands:
    """A JointState message's fields, laid out as JointStateTopicSystem writes them. Joints
    of another system in the message are skipped, their efforts too when listed."""
    own = plant_joints(params)
    unknown = tuple(name for name in names if name not in own)
    if len(set(names)) < len(names):
        return JointCommands(refusal="names a joint twice", unknown=unknown)
    position_listed = set(params["joints.position_command_joints"])
    positioned = [name for name in names if name in position_listed]
    # More position or velocity values than other joints named: some are for the plant's.
    if (len(velocities) > len(unknown)
            or (not position_listed and len(positions) > len(unknown))):
        return JointCommands(refusal="commands a position or velocity of the plant's joints: "
                                     "it takes effort commands only (and the positions of "
                                     "joints.position_command_joints)", unknown=unknown)
    if position_listed and len(positions) != len(positioned):
        return JointCommands(
            refusal=f"has {len(positions)} position values for the {len(positioned)} joints "
                    f"of joints.position_command_joints it names "
                    f"({', '.join(positioned) or 'none'})", unknown=unknown)
    listed = set(params["joints.effort_command_joints"])
    commanded = [name for name in names if name in listed]
    if len(efforts) != len(commanded):
        return JointCommands(
            refusal=f"has {len(efforts)} effort values for the {len(commanded)} joints of "
                    "joints.effort_command_joints it names "
                    f"({', '.join(commanded) or 'none'})", unknown=unknown)
    return JointCommands(_own(commanded, efforts, own), unknown=unknown,
                         positions=_own(positioned, positions, own)
                         if position_listed else ())


def _own(joints, values, own) -> tuple[tuple[str, float], ...]:
    """(joint, value) of the plant's joints (`own`) among `joints` with their `values`."""
    return tuple((name, float(value)) for name, value in zip(joints, values, strict=True)
                 if name in own)


def joint_inputs(params, plant, efforts) -> list[tuple[str, float]]:
    """The plant inputs the (joint, value) pairs command, in their order (an actuator
    joint's: its clutch's actuator command)."""
    if params.driveline is None:
        torques = {params["joints.base_name"]: ("drive_torque", 1.0),
                   params["joints.follower_name"]: ("load_torque", -1.0)}
        actuator = params["joints.actuator_name"]
        return [(plant.actuator_command(), effort) if joint == actuator else
                (torques[joint][0], torques[joint][1] * effort) for joint, effort in efforts]
    clutches = set(actuator_joints(params))
    return [(plant.actuator_command(joint) if joint in clutches else f"{joint}/torque", effort)
            for joint, effort in efforts]
