# clutch_sim parameters: every parameter with its default, unit, range and meaning.
# Use: clutch_sim_node --ros-args --params-file config/cone_clutch.yaml
#      clutch-sim simulate --params config/cone_clutch.yaml --scenario ...
# 'applies' says when a change made while the node runs takes effect: live (next step),
# on_reset (after ~/reset), at_start (read-only while running: restart the node).
# Units are SI, temperatures in kelvin, the cone half angle in degrees. A value outside its
# range is refused with a message naming the parameter, the value and the rule.
/**:
  ros__parameters:
    geometry:
      # [m] Contact surface maximum diameter do; 0.001 <= value <= 10; applies live
      outer_diameter: 0.15
      # [m] Contact surface minimum diameter di (must be below do); 0.001 <= value <= 10; applies
      # live
      inner_diameter: 0.1
      # [deg] Cone half angle alpha; 1 <= value < 90; applies live
      half_angle: 12.0
      # physical_signal: normal_force is the command; conserving_port: shift_force drives the
      # linkage body (physical_signal | conserving_port); applies on_reset
      shift_linkage_control: physical_signal
    shift_linkage:
      # [kg] Mass of the shift linkage body; 0.0001 <= value <= 1000; applies live
      mass: 0.5
      # [m] Ring-hub clearance when disengaged: travel before contact; 0 <= value <= 1; applies live
      clearance: 0.002
      # [N/m] Ring stop contact stiffness; 1 <= value <= 1e+10; applies live
      stop_stiffness: 1000000.0
      # [N*s/m] Ring stop contact damping; 0 <= value <= 1e+08; applies live
      stop_damping: 1000.0
      # Hard stop at the back: the linkage cannot travel past its disengaged rest position (same
      # stiffness and damping as the ring stop); applies live
      back_stop: true
      # [N*s/m] Viscous friction coefficient opposing linkage motion; 0 <= value <= 1e+08; applies
      # live
      viscous_friction: 100.0
      # Linkage travel direction that disengages the clutch (negative | positive); applies live
      disengage_direction: negative
    friction:
      # fixed kK; kK(|w|); kK(T) and kS(T); kK(T, |w|) and kS(T) (fixed | velocity | temperature |
      # temperature_velocity); applies live
      model: fixed
      # [1] Static (peak) friction coefficient kS, models fixed and velocity; 0 < value <= 2;
      # applies live
      static_coefficient: 0.35
      # [1] Kinetic friction coefficient kK, model fixed; 0 < value <= 2; applies live
      kinetic_coefficient: 0.3
      # [rad/s] Slip speed breakpoints |w|, strictly increasing; 0 <= value <= 1e+07; applies live
      relative_velocity_vector: [0.0, 100.0, 200.0]
      # [K] Temperature breakpoints, strictly increasing; 0 < value <= 100000; applies live
      temperature_vector: [273.15, 373.15, 473.15]
      # [1] kK at each relative velocity (model velocity) or temperature (model temperature); 0 <
      # value <= 2; applies live
      kinetic_coefficient_vector: [0.3, 0.28, 0.25]
      # [1] kS at each temperature (models temperature and temperature_velocity); 0 < value <= 2;
      # applies live
      static_coefficient_vector: [0.35, 0.33, 0.3]
      # [1] kK(T, |w|), row-major: one row per temperature, one column per relative velocity; 0 <
      # value <= 2; applies live
      kinetic_coefficient_matrix: [0.3, 0.29, 0.28, 0.28, 0.27, 0.26, 0.25, 0.24, 0.23]
      # Table interpolation: linear, or smooth (modified Akima) (linear | smooth); applies live
      interpolation: linear
      # Outside the breakpoints: continue the edge slope, hold the edge value, or stop (linear |
      # nearest | error); applies live
      extrapolation: linear
      # [rad/s] Slip speed below which an engaged clutch can lock; 0 < value <= 10; applies live
      velocity_tolerance: 0.001
      # [N] Normal force at or below which no friction torque is applied; 0 <= value <= 1e+06;
      # applies live
      threshold_force: 1.0
      # [N*m*s/rad] Viscous drag torque coefficient between the shafts; 0 <= value <= 10000; applies
      # live
      viscous_drag_coefficient: 0.0
    actuator:
      # ideal: normal_force is the command; hydraulic: pressure_command (Pa) to a valve and piston;
      # electromechanical: position_command (m) to a travel servo and spring curve (ideal |
      # hydraulic | electromechanical); applies at_start
      model: ideal
      # [s] Delay of the actuator command, rounded to whole plant steps (hydraulic and
      # electromechanical); 0 <= value <= 0.5; applies live
      dead_time: 0.005
      # [m] Lining wear before any heat (at start, after ~/reset, and live): moves the kiss point by
      # as much; 0 <= value <= 0.01; applies live
      initial_wear: 0.0
      # [m/J] Wear per joule of heat the clutch dissipates (real linings about 1e-12); 0 <= value <=
      # 1e-06; applies live
      wear_per_joule: 0.0
      # [s] Valve lag tau_v: tau_v dp_v/dt = p_cmd(t - dead_time) - p_v; 1e-05 <= value <= 10;
      # applies live
      hydraulic.valve_time_constant: 0.02
      # [Pa] Largest pressure_command accepted; 0 < value <= 1e+08; applies live
      hydraulic.max_pressure: 3000000.0
      # [m^2] Piston area A; 1e-06 <= value <= 1; applies live
      hydraulic.piston_area: 0.001
      # [N] Return spring force F0 at rest; 0 <= value <= 100000; applies live
      hydraulic.return_spring_preload: 100.0
      # [N/m] Return spring rate k; 1 <= value <= 1e+08; applies live
      hydraulic.return_spring_rate: 20000.0
      # [m] Piston stroke from rest to the kiss point of a new clutch; 0 <= value <= 0.1; applies
      # live
      hydraulic.stroke_to_kiss: 0.0015
      # [m^3/(s*Pa)] Feed conductance G at each oil temperature (flow limited by the valve and
      # passages); 1e-16 <= value <= 1e-06; applies live
      hydraulic.conductance_vector: [1.33e-11, 2.2e-11, 3.6e-11, 5.0e-11]
      # [K] Oil temperature breakpoints of conductance_vector, strictly increasing; 1 <= value <=
      # 1000; applies live
      hydraulic.oil_temperature_vector: [253.15, 278.15, 298.15, 333.15]
      # [K] Oil temperature: G is interpolated linearly, held at the end values outside; 1 <= value
      # <= 1000; applies live
      hydraulic.oil_temperature: 333.15
      # [s] Chamber pressure lag tau_c in contact: tau_c dp_c/dt = p_v - p_c; 1e-05 <= value <= 10;
      # applies live
      hydraulic.pressure_build_up_time_constant: 0.005
      # [s] Servo lag tau_a of the travel; 1e-05 <= value <= 10; applies live
      electromechanical.servo_time_constant: 0.01
      # [m/s] Largest servo speed; 0 < value <= 100; applies live
      electromechanical.max_speed: 0.1
      # [m] Largest position_command accepted (at most the last travel_vector value); 0 < value <=
      # 1; applies live
      electromechanical.max_travel: 0.006
      # [m] Travel breakpoints of a new clutch, strictly increasing; the first is the kiss point; 0
      # <= value <= 1; applies live
      electromechanical.travel_vector: [0.002, 0.003, 0.004, 0.005, 0.006]
      # [N] Normal force at each travel: starts at 0, never decreases; 0 <= value <= 1e+07; applies
      # live
      electromechanical.force_vector: [0.0, 400.0, 1100.0, 2000.0, 3000.0]
    thermal:
      # [J/K] Thermal mass of the clutch; 0.001 <= value <= 1e+09; applies live
      mass: 50.0
      # [K] Clutch temperature at start (at most limits.max_temperature); 0 < value <= 100000;
      # applies on_reset
      initial_temperature: 300.0
      # [K] Ambient temperature (at most limits.max_temperature); 0 < value <= 100000; applies live
      ambient_temperature: 300.0
      # [W/K] Thermal conductance to ambient; 0 is an insulated mass; 0 <= value <= 1e+06; applies
      # live
      ambient_conductance: 0.0
    plant:
      # [kg*m^2] Base (drive) shaft inertia J_B; 1e-06 <= value <= 10000; applies live
      base_inertia: 0.1
      # [kg*m^2] Follower (driven) shaft inertia J_F; 1e-06 <= value <= 10000; applies live
      follower_inertia: 0.2
      # [N*m*s/rad] Viscous damping of the base shaft; 0 <= value <= 10000; applies live
      base_damping: 0.0
      # [N*m*s/rad] Viscous damping of the follower shaft; 0 <= value <= 10000; applies live
      follower_damping: 0.0
      # [N*m] Drive torque on the base shaft when no command is received (|value| at most
      # limits.max_torque); applies live
      drive_torque: 0.0
      # [N*m] Resisting load torque on the follower shaft when no command is received (|value| at
      # most limits.max_torque); applies live
      load_torque: 0.0
    initial:
      # Clutch locked at start (needs equal speeds); applies on_reset
      locked: false
      # [rad/s] Base shaft speed at start (|value| at most limits.max_speed); applies on_reset
      base_speed: 0.0
      # [rad/s] Follower shaft speed at start (|value| at most limits.max_speed); applies on_reset
      follower_speed: 0.0
    faults:
      # Model a fault; applies on_reset
      enabled: false
      # What the faulted clutch does (cannot_transmit_power | cannot_unlock); applies on_reset
      behavior: cannot_transmit_power
      # time: at faults.trigger_time; temperature: when the clutch rises above
      # faults.trigger_temperature; external: only on request (time | temperature | external);
      # applies on_reset
      trigger: time
      # [s] Simulated time of a time-triggered fault; 0 <= value <= 1e+09; applies on_reset
      trigger_time: 1.0
      # [K] Clutch temperature above which a temperature-triggered fault fires; 0 < value <= 100000;
      # applies on_reset
      trigger_temperature: 400.0
    limits:
      # [N] Largest |normal_force| and |shift_force| command accepted; 0 < value <= 1e+09; applies
      # live
      max_force: 1000000.0
      # [N*m] Largest |drive_torque| and |load_torque| command accepted; 0 < value <= 1e+09; applies
      # live
      max_torque: 1000000.0
      # [rad/s] Largest |shaft speed| before the plant stops with an error; 0 < value <= 1e+07;
      # applies live
      max_speed: 100000.0
      # [K] Highest clutch temperature before the plant stops with an error; 0 < value <= 100000;
      # applies live
      max_temperature: 5000.0
    sim:
      # [Hz] Internal integration step rate (an integer multiple of sim.publish_rate); 0 < value <=
      # 1e+06; applies at_start
      step_rate: 10000.0
      # [Hz] Output (publish / CSV row) rate; 0 < value <= 100000; applies at_start
      publish_rate: 1000.0
      # realtime: advance with the wall clock; lockstep: advance sim.periods_per_step publish
      # periods per ~/step call; triggered: advance one publish period per message on
      # sim.trigger_topic (docs/node.md: Triggered lockstep) (realtime | lockstep | triggered);
      # applies at_start
      mode: realtime
      # triggered mode: the command topic whose every message applies the commands of the coming
      # period and advances the plant one publish period (a command topic of the plant, or
      # joint_commands). Not set: normal_force, or a single clutch's actuator model command
      # (pressure_command, position_command); applies at_start
      # trigger_topic: normal_force
      # lockstep mode: publish periods one ~/step call advances; 1 <= value <= 1e+06; applies live
      periods_per_step: 1
      # lockstep mode: a ~/step call publishes the state of every period it advances, not only the
      # last; applies live
      publish_every_period: false
      # [s] Age after which a command falls back to its default (force 0, torques to
      # plant.*_torque); 0 disables; 0 <= value <= 1e+06; applies live
      command_timeout: 0.0
      # Publish /clock with the simulated time; applies at_start
      publish_clock: false
      # [s] realtime mode: how long before each deadline the loop busy-waits for a tick on time (it
      # stops serving callbacks 300 us before, at most 30 % of the period, and sleeps in between);
      # longer costs CPU, shorter lets ticks start later; 0 <= value <= 0.001; applies at_start
      busy_wait: 0.0
      # realtime mode: SCHED_FIFO priority of the loop thread (1-99, needs root or CAP_SYS_NICE); 0
      # keeps normal scheduling; 0 <= value <= 99; applies at_start
      realtime_priority: 0
    joints:
      # JointState name of the base shaft; applies at_start
      base_name: base_shaft
      # JointState name of the follower shaft; applies at_start
      follower_name: follower_shaft
      # JointState name of the clutch actuator: its joint_commands effort is the normal force
      # (physical_signal) or the shift force (conserving_port); applies at_start
      actuator_name: clutch_actuator
      # joint_commands: the joints that have an effort command interface; the i-th effort value
      # belongs to the i-th of them in the message's name order (a hydraulic actuator's effort is
      # its pressure, Pa). Not set: the actuator joint alone (a driveline's: every clutch), less
      # electromechanical ones; applies at_start
      # effort_command_joints: [clutch_actuator]
      # joint_commands: the joints that have a position command interface, read from the message's
      # positions as effort_command_joints from its efforts: an electromechanical actuator's travel
      # (m); never a shaft. Not set: the electromechanical actuator joints (none without one);
      # applies at_start
      # position_command_joints: []
      # joint_states also carries the actuator joint (a driveline's: one per clutch, named after
      # it): position = the actuator model's stroke or travel, else the linkage position (m),
      # velocity = its speed (m/s), effort = applied normal force (N); applies at_start
      publish_actuator: false
    record:
      # Record the run to a rosbag2 bag (MCAP); applies at_start
      enabled: false
      # Bag directory to create; empty: clutch_sim_<date>-<time> in the working directory; applies
      # at_start
      path: ""
      # Replace an existing bag directory at record.path; applies at_start
      overwrite: false
