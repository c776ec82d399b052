# A wet cone clutch running in oil, closed by a hydraulic piston: the controller commands the
# valve's pressure (topic and scenario input `pressure_command`, Pa), not the normal force,
# which the plant then refuses. The valve's lag and dead time, the fill of the piston chamber
# against its return spring and the pressure build-up in contact lie between the two.
#   kiss pressure  p_kiss = (F0 + k stroke_to_kiss) / A = (100 N + 30 N) / 1e-3 m^2 = 1.3 bar
#   normal force   F_n = A (p_chamber - p_kiss): 16 bar gives about 1470 N
# In oil the friction coefficients are less than half a dry lining's, so the same torque needs
# more than twice the force. Other parameters keep their defaults (config/cone_clutch.yaml).
# Scenario: config/actuators/scenarios/hydraulic_fill_and_ramp.yaml.
/**:
  ros__parameters:
    friction:
      static_coefficient: 0.14         # [1] wet (oil-lubricated) lining, above kK
      kinetic_coefficient: 0.12        # [1]
      viscous_drag_coefficient: 0.002  # [N*m*s/rad] oil shear between the open cones
    thermal:
      mass: 80.0                       # [J/K] cones and the oil film they wet
      initial_temperature: 333.15      # [K] at oil temperature, 60 degC
      ambient_temperature: 333.15      # [K] the oil the clutch runs in
      ambient_conductance: 15.0        # [W/K] cooling oil flow
    actuator:
      model: hydraulic                 # takes pressure_command (Pa)
      dead_time: 0.005                 # [s] valve driver and signal path
      hydraulic:
        valve_time_constant: 0.02      # [s] proportional valve lag
        max_pressure: 2.0e+6           # [Pa] line pressure: commands above 20 bar refused
        piston_area: 1.0e-3            # [m^2] annular piston, about 36 mm wide at 50 mm mean radius
        return_spring_preload: 100.0   # [N] holds the piston back below 1 bar
        return_spring_rate: 2.0e+4     # [N/m]
        stroke_to_kiss: 0.0015         # [m] clearance the fill takes up
        oil_temperature: 333.15        # [K] warm oil: the fastest fill of the conductance table
        pressure_build_up_time_constant: 0.005   # [s] chamber pressure lag once in contact
