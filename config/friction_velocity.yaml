# Velocity-dependent kinetic friction kK(|w|): the coefficient falls with slip speed, as for a
# dry cone whose friction fades at high sliding speed. Other parameters keep their defaults.
/**:
  ros__parameters:
    friction:
      model: velocity
      static_coefficient: 0.36           # [1] above every kinetic value
      relative_velocity_vector: [0.0, 20.0, 60.0, 120.0, 250.0]   # [rad/s] |w| breakpoints
      kinetic_coefficient_vector: [0.32, 0.30, 0.28, 0.26, 0.25]  # [1] kK at each |w|
      interpolation: smooth              # modified Akima
      extrapolation: nearest             # hold the last value above 250 rad/s
