# The dual-clutch transmission of config/drivelines/dct.yaml with both clutches closed by
# hydraulic pistons, as in a wet DCT's clutch module: the controller commands each clutch's
# valve pressure (`c1/pressure_command`, `c2/pressure_command`, Pa) and the plant refuses
# `<clutch>/normal_force`. The shafts, gears and friction are dct.yaml's; the top-level
# actuator section applies to both clutches (clutches.<name>.actuator.* would override it).
#   kiss pressure  (F0 + k stroke_to_kiss) / A = (100 N + 30 N) / 1e-3 m^2 = 1.3 bar
#   normal force   A (p_chamber - p_kiss): 26.3 bar gives the 2500 N of dct_upshift.yaml
# Scenario: config/drivelines/scenarios/dct_hydraulic_upshift.yaml.
/**:
  ros__parameters:
    driveline:
      shafts: [engine, odd, even, output]
      clutches: [c1, c2]
      gears: [g1, g2]
    shafts:   # at rest, the engine idling at 100 rad/s (955 rpm)
      engine: {inertia: 0.2, damping: 0.01, torque: 0.0, initial_speed: 100.0}
      odd: {inertia: 0.02}
      even: {inertia: 0.02}
      output: {inertia: 1.5, damping: 0.05}
    clutches:
      c1: {base: engine, follower: odd, friction: {kinetic_coefficient: 0.28}}
      c2: {base: engine, follower: even, thermal: {mass: 60.0}}
    gears:
      g1: {base: odd, follower: output, ratio: 3.5}    # base speed = ratio x follower speed
      g2: {base: even, follower: output, ratio: 2.0}
    actuator:   # both clutches
      model: hydraulic                 # takes <clutch>/pressure_command (Pa)
      dead_time: 0.005                 # [s] valve driver and signal path
      hydraulic:
        valve_time_constant: 0.02      # [s] proportional valve lag
        max_pressure: 3.0e+6           # [Pa] line pressure: commands above 30 bar refused
        piston_area: 1.0e-3            # [m^2]
        return_spring_preload: 100.0   # [N] holds the piston back below 1 bar
        return_spring_rate: 2.0e+4     # [N/m]
        stroke_to_kiss: 0.0015         # [m] clearance the fill takes up
        oil_temperature: 333.15        # [K] warm gearbox oil
        pressure_build_up_time_constant: 0.005   # [s] chamber pressure lag once in contact
