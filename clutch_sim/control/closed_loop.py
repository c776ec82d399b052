"""The example engagement controller behind the headless controller interface
(clutch_sim/run/controller_loop.py), and what it shares with its ROS node
(msg_adapters/engagement_controller.py): the laws by `actuator`, their settings read by name,
and time counted from the first state's stamp.

    clutch-sim simulate --scenario FILE \\
        --controller clutch_sim.control.closed_loop:engagement_controller

Its settings are the node's parameters, by the same names (`actuator`, `base_joint`,
`follower_joint` and every field of the settings classes); it reads nothing of the plant's
parameters: what it knows of the plant is its settings and what it learns. The states it is
given need only what the test kit's PlantState has (`shafts[name].speed_rad_s`,
`stamp_ns`): this layer imports none of the plant's.
"""

from collections.abc import Callable, Mapping
from dataclasses import fields

from clutch_sim.control.actuator_engagement import (
    ACTUATOR_FORCE_SETTINGS,
    HOLDING,
    RELEASED,
    FillSettings,
    HydraulicEngagementController,
)
from clutch_sim.control.electromechanical_engagement import (
    ApproachSettings,
    ElectromechanicalEngagementController,
)
from clutch_sim.control.engagement import EngagementController, EngagementSettings
from clutch_sim.control.hydraulic_model import HydraulicModelSettings
from clutch_sim.control.kiss_point import LearningSettings
from clutch_sim.control.servo_model import ServoModelSettings
from clutch_sim.sim_time import to_s

JOINT_PARAMETERS = {"base_joint": "base_shaft", "follower_joint": "follower_shaft"}
# `actuator`: what the controller commands, through which controller and the settings
# classes besides EngagementSettings whose fields are its parameters (no name in two).
ACTUATORS = {
    "": ("normal_force", None, ()),
    "hydraulic": ("pressure_command", HydraulicEngagementController,
                  (FillSettings, HydraulicModelSettings, LearningSettings)),
    "electromechanical": ("position_command", ElectromechanicalEngagementController,
                          (ApproachSettings, ServoModelSettings, LearningSettings)),
}
# A setting's raw value by its name, given its default: a ROS parameter, a dict entry.
SettingReader = Callable[[str, object], object]


class ForceEngagements:
    """The normal force law, engagement after engagement: the interface of the actuator
    modes' controllers (arm, release, phase, command) around EngagementController."""

    def __init__(self, settings: EngagementSettings):
        self.force_settings = settings
        self.law = EngagementController(settings)
        self.released = False
        self.engagements = 0  # started so far

    @property
    def profile(self):
        return self.law.profile

    @property
    def phase(self) -> str:
        if self.released:
            return RELEASED
        if self.law.profile is None:
            return "armed"
        return HOLDING if self.law.holding else "torque"

    def arm(self) -> None:
        self.law = EngagementController(self.force_settings)
        self.released = False

    def release(self) -> None:
        self.released = True

    def command(self, time_s: float, base_speed_rad_s: float,
                follower_speed_rad_s: float) -> float:
        """The normal force command, N."""
        if self.released:
            return 0.0
        if self.law.profile is None:
            self.engagements += 1
        return self.law.command_n(time_s, base_speed_rad_s, follower_speed_rad_s)


def engagement_law(actuator: object, setting: SettingReader):
    """(the command's input name, the controller) for `actuator`, each setting read by
    `setting`; ValueError naming a bad one."""
    if actuator not in ACTUATORS:
        raise ValueError(f"actuator = {actuator!r}: must be one of "
                         f"{', '.join(repr(name) for name in ACTUATORS)}")
    command, controller_class, settings_classes = ACTUATORS[actuator]
    # Behind an actuator the force law needs lower slip gains: its defaults differ.
    force_defaults = ACTUATOR_FORCE_SETTINGS if actuator else EngagementSettings()
    force = EngagementSettings(**settings_values(force_defaults, setting))
    if controller_class is None:
        return command, ForceEngagements(force)
    return command, controller_class(
        force, *(kind(**settings_values(kind(), setting)) for kind in settings_classes))


def settings_values(defaults, setting: SettingReader) -> dict[str, object]:
    """Each field of the settings `defaults` read by `setting` (a number, or an array of
    numbers for a tuple, offered as a list)."""
    values = {}
    for item in fields(defaults):
        default = getattr(defaults, item.name)
        value = setting(item.name, list(default) if isinstance(default, tuple) else default)
        values[item.name] = (tuple(_number(item.name, v) for v in _sequence(item.name, value))
                             if isinstance(default, tuple) else _number(item.name, value))
    return values


def check_joint_names(joints: Mapping[str, object]) -> None:
    for name, value in joints.items():
        if not isinstance(value, str) or not value:
            raise ValueError(f"{name} = {value!r}: must be a joint name")


class StampClock:
    """The controller's time: seconds since the first state's stamp, counted in whole
    nanoseconds (a stamp of wall-clock size as a float second would lose a fraction of a
    microsecond)."""

    def __init__(self):
        self.origin_ns: int | None = None

    def time_s(self, stamp_ns: int) -> float:
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        return to_s(stamp_ns - self.origin_ns)


class EngagementLoop:
    """The example controller as a headless one (clutch_sim.run.controller_loop's
    interface): one command per state, as the node answers each joint_states."""

    def __init__(self, command: str, law, joints: Mapping[str, str], learns: bool):
        self.command_names = (command,)
        self.law, self.learns = law, learns
        self.base_joint, self.follower_joint = joints["base_joint"], joints["follower_joint"]
        self.clock = StampClock()

    def commands(self, state) -> dict[str, float]:
        try:
            base, follower = (state.shafts[name].speed_rad_s
                              for name in (self.base_joint, self.follower_joint))
        except KeyError as missing:
            raise ValueError(f"the state has the shafts {', '.join(state.shafts)}: no "
                             f"{missing} (base_joint and follower_joint name them)") from None
        value = self.law.command(self.clock.time_s(state.stamp_ns), base, follower)
        if self.learns:
            self.law.learn_pending()
        return {self.command_names[0]: value}


def engagement_controller(params, controller_params: Mapping[str, object]) -> EngagementLoop:
    """The factory (`MODULE:FACTORY` = clutch_sim.control.closed_loop:engagement_controller).
    `params` (the plant's) are not read; `controller_params` are the node's parameters by
    name, each defaulting as there; ValueError naming a bad or unknown one."""
    unread = dict(controller_params)

    def setting(name: str, default: object) -> object:
        return unread.pop(name, default)

    joints = {name: setting(name, default) for name, default in JOINT_PARAMETERS.items()}
    check_joint_names(joints)
    actuator = setting("actuator", "")
    command, law = engagement_law(actuator, setting)
    if unread:
        raise ValueError(f"unknown controller parameter {min(unread)!r}: the example "
                         "engagement controller's are its node's (docs/engagement_controller.md)")
    return EngagementLoop(command, law, joints, learns=bool(actuator))


def _sequence(name: str, value: object) -> list:
    if not isinstance(value, list | tuple) or not value:
        raise ValueError(f"{name} = {value!r}: must be an array of numbers")
    return list(value)


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} = {value!r}: must be a number")
    return float(value)
