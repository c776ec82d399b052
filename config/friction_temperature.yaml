# Temperature-dependent friction kK(T), kS(T): friction fades as the clutch heats up.
/**:
  ros__parameters:
    friction:
      model: temperature
      temperature_vector: [273.15, 323.15, 373.15, 473.15]     # [K]
      kinetic_coefficient_vector: [0.31, 0.30, 0.28, 0.24]     # [1] kK at each temperature
      static_coefficient_vector: [0.36, 0.35, 0.33, 0.29]      # [1] kS at each temperature
      interpolation: linear
      extrapolation: linear
    thermal:
      mass: 50.0                          # [J/K]
      initial_temperature: 300.0          # [K]
      ambient_temperature: 300.0          # [K]
      ambient_conductance: 2.0            # [W/K] slow cooling to ambient
