# A two-speed automatic on one planetary gear set, as an electric or hybrid drive's two-speed
# does it: the input drives the sun, the carrier drives the wheels through the final drive.
#   low   brake b_low holds the ring:  carrier = sun / (1 + ratio) = sun / 2.5
#   high  clutch c_high joins sun and ring: the whole set turns as one (direct drive)
# An upshift hands the reaction over from the brake to the clutch (a clutch-to-clutch shift).
# The wheel carries the car (1500 kg at a 0.3 m radius) and its road load: air drag
# 0.5 rho cd A r^3 = 0.5 x 1.2 x 0.3 x 2.2 x 0.027 = 0.011 N m s^2 (quadratic_drag) and the
# tyres' rolling loss (damping). Ground is the housing: b_low's slip is the ring's speed.
# Scenario: config/drivelines/scenarios/planetary_two_speed_upshift.yaml.
/**:
  ros__parameters:
    driveline:
      shafts: [sun, ring, carrier, wheel]
      clutches: [b_low, c_high]
      gears: [final]
      planetaries: [p1]
    shafts:   # at rest
      sun: {inertia: 0.3, damping: 0.02}    # with the engine side (motor or converter)
      ring: {inertia: 0.02}
      carrier: {inertia: 0.05}
      wheel: {inertia: 135.0, damping: 2.0, quadratic_drag: 0.011}
    planetaries:
      p1: {sun: sun, ring: ring, carrier: carrier, ratio: 1.5}   # ring teeth / sun teeth
    clutches:
      b_low: {base: ground, follower: ring}    # a brake
      c_high: {base: sun, follower: ring}
    gears:
      final: {base: carrier, follower: wheel, ratio: 6.0}   # carrier speed = 6 x wheel
    thermal: {mass: 500.0}   # [J/K] every clutch: about 1.1 kg of steel
