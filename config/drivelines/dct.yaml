# A dual-clutch transmission: the engine drives two input shafts through clutches c1 (odd
# gears) and c2 (even gears); each input shaft drives the output through its gear, so both
# paths meet again at the output. Every clutch takes the top-level sections (geometry,
# friction, thermal, ...) and overrides only what differs.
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
