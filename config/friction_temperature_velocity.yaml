# Temperature and velocity dependent friction kK(T, |w|) with kS(T).
/**:
  ros__parameters:
    friction:
      model: temperature_velocity
      temperature_vector: [273.15, 373.15, 473.15]             # [K] matrix rows
      relative_velocity_vector: [0.0, 100.0, 200.0]            # [rad/s] matrix columns
      kinetic_coefficient_matrix: [0.31, 0.30, 0.29,           # [1] row at 273.15 K
                                   0.29, 0.28, 0.27,           #     row at 373.15 K
                                   0.26, 0.25, 0.24]           #     row at 473.15 K
      static_coefficient_vector: [0.36, 0.34, 0.31]            # [1] kS at each temperature
      interpolation: smooth
      extrapolation: nearest
