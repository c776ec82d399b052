# A dry cone clutch closed by an electromechanical actuator: a motor and ball screw move the
# release bearing against the clutch's cushion spring. The controller commands the travel
# (topic and scenario input `position_command`, m), not the normal force, which the plant then
# refuses. The servo follows with a lag, at most at its top speed; the normal force is the
# cushion spring's curve of the travel: zero up to the kiss point (2 mm on a new clutch; lining
# wear moves it out by as much), then progressively stiffer up to 3000 N at full travel.
# Dry linings keep the default friction coefficients (kK 0.3, kS 0.35). Other parameters keep
# their defaults (config/cone_clutch.yaml).
# Scenario: config/actuators/scenarios/electromechanical_travel_ramp.yaml.
/**:
  ros__parameters:
    actuator:
      model: electromechanical         # takes position_command (m)
      dead_time: 0.002                 # [s] motor controller and bus
      initial_wear: 0.0                # [m] a new clutch
      electromechanical:
        servo_time_constant: 0.01      # [s] position loop of the motor controller
        max_speed: 0.1                 # [m/s] top speed of the ball screw
        max_travel: 0.006              # [m] end stop: commands beyond it are refused
        travel_vector: [0.002, 0.003, 0.004, 0.005, 0.006]      # [m] kiss point first
        force_vector: [0.0, 400.0, 1100.0, 2000.0, 3000.0]      # [N] cushion spring curve
