# A stepped chain of three clutches, engine -c1-> s1 -c2-> s2 -c3-> output, as a stepped
# automatic's shift elements lock one after another. c3 is the strongest (larger cone).
/**:
  ros__parameters:
    driveline:
      shafts: [engine, s1, s2, output]
      clutches: [c1, c2, c3]
    shafts:
      engine: {inertia: 0.2, damping: 0.01, initial_speed: 200.0}
      s1: {inertia: 0.05}
      s2: {inertia: 0.05}
      output: {inertia: 0.6, damping: 0.05, torque: -10.0}
    clutches:
      c1: {base: engine, follower: s1}
      c2: {base: s1, follower: s2}
      c3: {base: s2, follower: output, geometry: {outer_diameter: 0.2}}
