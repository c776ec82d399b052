# The gear set of config/drivelines/planetary_two_speed.yaml with the brake replaced by a
# one-way clutch, as a stepped automatic's first gear: the freewheel f_low keeps the ring
# from turning backward, so it takes the low gear's reaction without any command, and lets
# it turn forward freely. Applying c_high (sun to ring) for second gear drags the ring
# forward: the freewheel overruns by itself, so the upshift needs no release timing.
#   low   f_low holds the ring:  carrier = sun / (1 + ratio) = sun / 2.5
#   high  c_high locked: direct drive, f_low overrunning at the ring's (the sun's) speed
# f_low is never engaged (no normal force): a plain freewheel. Its slip, the ring's speed
# (wF - wB with ground as the base), never goes negative.
# Scenario: config/drivelines/scenarios/freewheel_upshift.yaml.
/**:
  ros__parameters:
    driveline:
      shafts: [sun, ring, carrier, wheel]
      clutches: [f_low, c_high]
      gears: [final]
      planetaries: [p1]
    shafts:   # at rest
      sun: {inertia: 0.3, damping: 0.02}    # with the engine side (motor or converter)
      ring: {inertia: 0.02}
      carrier: {inertia: 0.05}
      wheel: {inertia: 135.0, damping: 2.0, quadratic_drag: 0.011}   # the car, road load
    planetaries:
      p1: {sun: sun, ring: ring, carrier: carrier, ratio: 1.5}   # ring teeth / sun teeth
    clutches:
      f_low: {base: ground, follower: ring, one_way: true}   # the freewheel
      c_high: {base: sun, follower: ring}
    gears:
      final: {base: carrier, follower: wheel, ratio: 6.0}   # carrier speed = 6 x wheel
    thermal: {mass: 500.0}   # [J/K] every clutch: about 1.1 kg of steel
