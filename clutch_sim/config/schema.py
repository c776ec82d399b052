"""The parameter contract: every parameter's name, type, default, unit and meaning.

One table serves the YAML loader, the validator, the ROS parameter descriptors and the
documentation, so a parameter is described in exactly one place.
"""

from dataclasses import dataclass

FLOAT = "float"
INT = "int"
BOOL = "bool"
STRING = "string"
ENUM = "enum"
FLOAT_LIST = "float_list"
STRING_LIST = "string_list"
PATH = "path"  # a string that may be empty

# When a changed value takes effect in a running node.
LIVE = "live"  # at the next step, the plant keeps its state
ON_RESET = "on_reset"  # stored now, used from the next ~/reset
AT_START = "at_start"  # read-only while running: restart the node


@dataclass(frozen=True)
class ParamSpec:
    """One parameter. `minimum`/`maximum` are bounds; `*_exclusive` says whether the bound
    itself is refused. `choices` lists the words an enum takes."""

    name: str
    kind: str
    default: object
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    minimum_exclusive: bool = False
    maximum_exclusive: bool = False
    choices: tuple[str, ...] = ()
    applies: str = LIVE
    # The default follows other parameters (its description says how): a parameters file
    # that sets it fixes it, so the shipped file leaves it out (commented).
    implied: bool = False
    may_be_empty: bool = False  # a STRING_LIST that may list nothing

    @property
    def section(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def range_text(self) -> str:
        """The bounds as text, e.g. '0 < value < 90' ('' when unbounded); for a list the
        bound holds for every element."""
        low = "" if self.minimum is None else (
            f"{self.minimum:g} {'<' if self.minimum_exclusive else '<='} ")
        high = "" if self.maximum is None else (
            f" {'<' if self.maximum_exclusive else '<='} {self.maximum:g}")
        return f"{low}value{high}" if low or high else ""


# The upper bounds (and the lower ones above zero) keep every parameter within what a real
# clutch rig has, generously: beyond them the arithmetic stops meaning anything (an inertia
# of 1e-300 kg m^2, a coefficient of 1e200), and within them no step can overflow.
def _positive(name, default, unit, description, maximum, applies=LIVE):
    return ParamSpec(name, FLOAT, default, unit, description, minimum=0.0,
                     minimum_exclusive=True, maximum=maximum, applies=applies)


def _at_least(name, default, unit, description, minimum, maximum, applies=LIVE):
    return ParamSpec(name, FLOAT, default, unit, description, minimum=minimum,
                     maximum=maximum, applies=applies)


def _non_negative(name, default, unit, description, maximum, applies=LIVE):
    return _at_least(name, default, unit, description, 0.0, maximum, applies)


def _real(name, default, unit, description, applies=LIVE):
    """Bounded by a cross rule against a limits.* parameter (clutch_sim.config.parameters)."""
    return ParamSpec(name, FLOAT, default, unit, description, applies=applies)


def _enum(name, choices, description, applies=LIVE):
    return ParamSpec(name, ENUM, choices[0], "", description, choices=tuple(choices),
                     applies=applies)


def _flag(name, default, description, applies=LIVE):
    return ParamSpec(name, BOOL, default, "", description, applies=applies)


def _vector(name, default, unit, description, minimum, maximum, minimum_exclusive=True):
    """A list of numbers; the bounds apply to every element."""
    return ParamSpec(name, FLOAT_LIST, tuple(default), unit, description, minimum=minimum,
                     maximum=maximum, minimum_exclusive=minimum_exclusive)


MAX_COEFFICIENT = 2.0  # friction coefficients: dry 0.2-0.4, in oil 0.05-0.1


PARAMETERS: tuple[ParamSpec, ...] = (
    # Geometry of the conical contact.
    _at_least("geometry.outer_diameter", 0.150, "m", "Contact surface maximum diameter do",
              1e-3, 10.0),
    _at_least("geometry.inner_diameter", 0.100, "m",
              "Contact surface minimum diameter di (must be below do)", 1e-3, 10.0),
    ParamSpec("geometry.half_angle", FLOAT, 12.0, "deg", "Cone half angle alpha",
              minimum=1.0, maximum=90.0, maximum_exclusive=True),
    _enum("geometry.shift_linkage_control", ("physical_signal", "conserving_port"),
          "physical_signal: normal_force is the command; conserving_port: shift_force drives "
          "the linkage body", applies=ON_RESET),
    # Shift linkage body (conserving_port mode only).
    _at_least("shift_linkage.mass", 0.5, "kg", "Mass of the shift linkage body", 1e-4, 1e3),
    _non_negative("shift_linkage.clearance", 0.002, "m",
                  "Ring-hub clearance when disengaged: travel before contact", 1.0),
    _at_least("shift_linkage.stop_stiffness", 1.0e6, "N/m", "Ring stop contact stiffness",
              1.0, 1e10),
    _non_negative("shift_linkage.stop_damping", 1.0e3, "N*s/m", "Ring stop contact damping",
                  1e8),
    _flag("shift_linkage.back_stop", True,
          "Hard stop at the back: the linkage cannot travel past its disengaged rest "
          "position (same stiffness and damping as the ring stop)"),
    _non_negative("shift_linkage.viscous_friction", 100.0, "N*s/m",
                  "Viscous friction coefficient opposing linkage motion", 1e8),
    _enum("shift_linkage.disengage_direction", ("negative", "positive"),
          "Linkage travel direction that disengages the clutch"),
    # Friction.
    _enum("friction.model", ("fixed", "velocity", "temperature", "temperature_velocity"),
          "fixed kK; kK(|w|); kK(T) and kS(T); kK(T, |w|) and kS(T)"),
    _positive("friction.static_coefficient", 0.35, "1",
              "Static (peak) friction coefficient kS, models fixed and velocity",
              MAX_COEFFICIENT),
    _positive("friction.kinetic_coefficient", 0.30, "1",
              "Kinetic friction coefficient kK, model fixed", MAX_COEFFICIENT),
    _vector("friction.relative_velocity_vector", (0.0, 100.0, 200.0), "rad/s",
            "Slip speed breakpoints |w|, strictly increasing", minimum=0.0, maximum=1e7,
            minimum_exclusive=False),
    _vector("friction.temperature_vector", (273.15, 373.15, 473.15), "K",
            "Temperature breakpoints, strictly increasing", minimum=0.0, maximum=1e5),
    _vector("friction.kinetic_coefficient_vector", (0.30, 0.28, 0.25), "1",
            "kK at each relative velocity (model velocity) or temperature (model temperature)",
            minimum=0.0, maximum=MAX_COEFFICIENT),
    _vector("friction.static_coefficient_vector", (0.35, 0.33, 0.30), "1",
            "kS at each temperature (models temperature and temperature_velocity)",
            minimum=0.0, maximum=MAX_COEFFICIENT),
    _vector("friction.kinetic_coefficient_matrix",
            (0.30, 0.29, 0.28, 0.28, 0.27, 0.26, 0.25, 0.24, 0.23), "1",
            "kK(T, |w|), row-major: one row per temperature, one column per relative velocity",
            minimum=0.0, maximum=MAX_COEFFICIENT),
    _enum("friction.interpolation", ("linear", "smooth"),
          "Table interpolation: linear, or smooth (modified Akima)"),
    _enum("friction.extrapolation", ("linear", "nearest", "error"),
          "Outside the breakpoints: continue the edge slope, hold the edge value, or stop"),
    _positive("friction.velocity_tolerance", 0.001, "rad/s",
              "Slip speed below which an engaged clutch can lock", 10.0),
    _non_negative("friction.threshold_force", 1.0, "N",
                  "Normal force at or below which no friction torque is applied", 1e6),
    _non_negative("friction.viscous_drag_coefficient", 0.0, "N*m*s/rad",
                  "Viscous drag torque coefficient between the shafts", 1e4),
    # Actuator between the controller's command and the normal force (physical_signal mode
    # only). Ranges: every time constant and rate a real valve, piston or servo has, and
    # more; the models integrate with exact exponentials, so none is too fast for the step.
    _enum("actuator.model", ("ideal", "hydraulic", "electromechanical"),
          "ideal: normal_force is the command; hydraulic: pressure_command (Pa) to a valve and "
          "piston; electromechanical: position_command (m) to a travel servo and spring curve",
          applies=AT_START),
    _non_negative("actuator.dead_time", 0.005, "s",
                  "Delay of the actuator command, rounded to whole plant steps (hydraulic and "
                  "electromechanical)", 0.5),
    _non_negative("actuator.initial_wear", 0.0, "m",
                  "Lining wear before any heat (at start, after ~/reset, and live): moves the "
                  "kiss point by as much",
                  0.01),
    _non_negative("actuator.wear_per_joule", 0.0, "m/J",
                  "Wear per joule of heat the clutch dissipates (real linings about 1e-12)",
                  1e-6),
    _at_least("actuator.hydraulic.valve_time_constant", 0.02, "s",
              "Valve lag tau_v: tau_v dp_v/dt = p_cmd(t - dead_time) - p_v", 1e-5, 10.0),
    _positive("actuator.hydraulic.max_pressure", 3.0e6, "Pa",
              "Largest pressure_command accepted", 1e8),
    _at_least("actuator.hydraulic.piston_area", 1.0e-3, "m^2", "Piston area A", 1e-6, 1.0),
    _non_negative("actuator.hydraulic.return_spring_preload", 100.0, "N",
                  "Return spring force F0 at rest", 1e5),
    _at_least("actuator.hydraulic.return_spring_rate", 2.0e4, "N/m",
              "Return spring rate k", 1.0, 1e8),
    _non_negative("actuator.hydraulic.stroke_to_kiss", 0.0015, "m",
                  "Piston stroke from rest to the kiss point of a new clutch", 0.1),
    _vector("actuator.hydraulic.conductance_vector", (1.33e-11, 2.2e-11, 3.6e-11, 5.0e-11),
            "m^3/(s*Pa)", "Feed conductance G at each oil temperature (flow limited by the "
            "valve and passages)", minimum=1e-16, maximum=1e-6, minimum_exclusive=False),
    _vector("actuator.hydraulic.oil_temperature_vector", (253.15, 278.15, 298.15, 333.15),
            "K", "Oil temperature breakpoints of conductance_vector, strictly increasing",
            minimum=1.0, maximum=1e3, minimum_exclusive=False),
    _at_least("actuator.hydraulic.oil_temperature", 333.15, "K",
              "Oil temperature: G is interpolated linearly, held at the end values outside",
              1.0, 1e3),
    _at_least("actuator.hydraulic.pressure_build_up_time_constant", 0.005, "s",
              "Chamber pressure lag tau_c in contact: tau_c dp_c/dt = p_v - p_c", 1e-5, 10.0),
    _at_least("actuator.electromechanical.servo_time_constant", 0.01, "s",
              "Servo lag tau_a of the travel", 1e-5, 10.0),
    _positive("actuator.electromechanical.max_speed", 0.1, "m/s", "Largest servo speed",
              100.0),
    _positive("actuator.electromechanical.max_travel", 0.006, "m",
              "Largest position_command accepted (at most the last travel_vector value)",
              1.0),
    _vector("actuator.electromechanical.travel_vector", (0.002, 0.003, 0.004, 0.005, 0.006),
            "m", "Travel breakpoints of a new clutch, strictly increasing; the first is the "
            "kiss point", minimum=0.0, maximum=1.0, minimum_exclusive=False),
    _vector("actuator.electromechanical.force_vector", (0.0, 400.0, 1100.0, 2000.0, 3000.0),
            "N", "Normal force at each travel: starts at 0, never decreases", minimum=0.0,
            maximum=1e7, minimum_exclusive=False),
    # Thermal mass of the clutch.
    _at_least("thermal.mass", 50.0, "J/K", "Thermal mass of the clutch", 1e-3, 1e9),
    _positive("thermal.initial_temperature", 300.0, "K",
              "Clutch temperature at start (at most limits.max_temperature)", 1e5,
              applies=ON_RESET),
    _positive("thermal.ambient_temperature", 300.0, "K",
              "Ambient temperature (at most limits.max_temperature)", 1e5),
    _non_negative("thermal.ambient_conductance", 0.0, "W/K",
                  "Thermal conductance to ambient; 0 is an insulated mass", 1e6),
    # The two shafts around the clutch.
    _at_least("plant.base_inertia", 0.1, "kg*m^2", "Base (drive) shaft inertia J_B",
              1e-6, 1e4),
    _at_least("plant.follower_inertia", 0.2, "kg*m^2", "Follower (driven) shaft inertia J_F",
              1e-6, 1e4),
    _non_negative("plant.base_damping", 0.0, "N*m*s/rad", "Viscous damping of the base shaft",
                  1e4),
    _non_negative("plant.follower_damping", 0.0, "N*m*s/rad",
                  "Viscous damping of the follower shaft", 1e4),
    _real("plant.drive_torque", 0.0, "N*m",
          "Drive torque on the base shaft when no command is received (|value| at most "
          "limits.max_torque)"),
    _real("plant.load_torque", 0.0, "N*m",
          "Resisting load torque on the follower shaft when no command is received (|value| "
          "at most limits.max_torque)"),
    # Initial state.
    _flag("initial.locked", False, "Clutch locked at start (needs equal speeds)",
          applies=ON_RESET),
    _real("initial.base_speed", 0.0, "rad/s",
          "Base shaft speed at start (|value| at most limits.max_speed)", applies=ON_RESET),
    _real("initial.follower_speed", 0.0, "rad/s",
          "Follower shaft speed at start (|value| at most limits.max_speed)", applies=ON_RESET),
    # Faults.
    _flag("faults.enabled", False, "Model a fault", applies=ON_RESET),
    _enum("faults.behavior", ("cannot_transmit_power", "cannot_unlock"),
          "What the faulted clutch does", applies=ON_RESET),
    _enum("faults.trigger", ("time", "temperature", "external"),
          "time: at faults.trigger_time; temperature: when the clutch rises above "
          "faults.trigger_temperature; external: only on request", applies=ON_RESET),
    _non_negative("faults.trigger_time", 1.0, "s", "Simulated time of a time-triggered fault",
                  1e9, applies=ON_RESET),
    _positive("faults.trigger_temperature", 400.0, "K",
              "Clutch temperature above which a temperature-triggered fault fires", 1e5,
              applies=ON_RESET),
    # Limits: a command beyond them is rejected like a non-finite one; a state beyond them
    # stops the plant with an error (until ~/reset) instead of publishing nonsense.
    _positive("limits.max_force", 1.0e6, "N",
              "Largest |normal_force| and |shift_force| command accepted", 1e9),
    _positive("limits.max_torque", 1.0e6, "N*m",
              "Largest |drive_torque| and |load_torque| command accepted", 1e9),
    _positive("limits.max_speed", 1.0e5, "rad/s",
              "Largest |shaft speed| before the plant stops with an error", 1e7),
    _positive("limits.max_temperature", 5000.0, "K",
              "Highest clutch temperature before the plant stops with an error", 1e5),
    # Stepping.
    _positive("sim.step_rate", 10000.0, "Hz",
              "Internal integration step rate (an integer multiple of sim.publish_rate)", 1e6,
              applies=AT_START),
    _positive("sim.publish_rate", 1000.0, "Hz", "Output (publish / CSV row) rate", 1e5,
              applies=AT_START),
    # Node only: ignored by the headless model.
    _enum("sim.mode", ("realtime", "lockstep", "triggered"),
          "realtime: advance with the wall clock; lockstep: advance sim.periods_per_step "
          "publish periods per ~/step call; triggered: advance one publish period per message "
          "on sim.trigger_topic (docs/node.md: Triggered lockstep)", applies=AT_START),
    ParamSpec("sim.trigger_topic", STRING, "normal_force", "",
              "triggered mode: the command topic whose every message applies the commands "
              "of the coming period and advances the plant one publish period (a command "
              "topic of the plant, or joint_commands). Not set: normal_force, or a single "
              "clutch's actuator model command (pressure_command, position_command)",
              applies=AT_START, implied=True),
    ParamSpec("sim.periods_per_step", INT, 1, "",
              "lockstep mode: publish periods one ~/step call advances", minimum=1,
              maximum=1_000_000),
    _flag("sim.publish_every_period", False,
          "lockstep mode: a ~/step call publishes the state of every period it advances, "
          "not only the last"),
    _non_negative("sim.command_timeout", 0.0, "s",
                  "Age after which a command falls back to its default (force 0, torques to "
                  "plant.*_torque); 0 disables", 1e6),
    _flag("sim.publish_clock", False, "Publish /clock with the simulated time",
          applies=AT_START),
    _non_negative("sim.busy_wait", 0.0, "s",
                  "realtime mode: how long before each deadline the loop busy-waits for a "
                  "tick on time (it stops serving callbacks 300 us before, at most 30 % of the "
                  "period, and sleeps in between); longer costs CPU, shorter lets ticks start "
                  "later", 0.001, applies=AT_START),
    ParamSpec("sim.realtime_priority", INT, 0, "",
              "realtime mode: SCHED_FIFO priority of the loop thread (1-99, needs root or "
              "CAP_SYS_NICE); 0 keeps normal scheduling", minimum=0, maximum=99,
              applies=AT_START),
    ParamSpec("joints.base_name", STRING, "base_shaft", "",
              "JointState name of the base shaft", applies=AT_START),
    ParamSpec("joints.follower_name", STRING, "follower_shaft", "",
              "JointState name of the follower shaft", applies=AT_START),
    ParamSpec("joints.actuator_name", STRING, "clutch_actuator", "",
              "JointState name of the clutch actuator: its joint_commands effort is the "
              "normal force (physical_signal) or the shift force (conserving_port)",
              applies=AT_START),
    ParamSpec("joints.effort_command_joints", STRING_LIST, ("clutch_actuator",), "",
              "joint_commands: the joints that have an effort command interface; the i-th "
              "effort value belongs to the i-th of them in the message's name order (a "
              "hydraulic actuator's effort is its pressure, Pa). Not set: the actuator joint "
              "alone (a driveline's: every clutch), less electromechanical ones",
              applies=AT_START, implied=True, may_be_empty=True),
    ParamSpec("joints.position_command_joints", STRING_LIST, (), "",
              "joint_commands: the joints that have a position command interface, read from "
              "the message's positions as effort_command_joints from its efforts: an "
              "electromechanical actuator's travel (m); never a shaft. Not set: the "
              "electromechanical actuator joints (none without one)", applies=AT_START,
              implied=True, may_be_empty=True),
    _flag("joints.publish_actuator", False,
          "joint_states also carries the actuator joint (a driveline's: one per clutch, named "
          "after it): position = the actuator model's stroke or travel, else the linkage "
          "position (m), velocity = its speed (m/s), effort = applied normal force (N)",
          applies=AT_START),
    # Recording (node only; the headless runner records with --record).
    _flag("record.enabled", False, "Record the run to a rosbag2 bag (MCAP)", applies=AT_START),
    ParamSpec("record.path", PATH, "", "",
              "Bag directory to create; empty: clutch_sim_<date>-<time> in the working "
              "directory", applies=AT_START),
    _flag("record.overwrite", False, "Replace an existing bag directory at record.path",
          applies=AT_START),
)

PARAMETERS_BY_NAME: dict[str, ParamSpec] = {spec.name: spec for spec in PARAMETERS}


def defaults() -> dict[str, object]:
    """The default value of every parameter, keyed by its dotted name."""
    return {spec.name: spec.default for spec in PARAMETERS}
