# The launch of config/drivelines/launch.yaml with a compliant halfshaft: the engine drives
# the gearbox input through clutch c, the gearbox and final drive (one ratio, 12) drive the
# axle (differential), and the halfshafts (both sides as one spring) twist between the axle
# and the wheel, which carries the car (1500 kg at a 0.3 m radius) and its road load: air
# drag 0.5 rho cd A r^3 = 0.011 N m s^2 (quadratic_drag) and the tyres' rolling loss.
# Locked, the engine side reflected to the axle (0.28 x 12^2 = 40.3 kg m^2) swings against
# the car on the halfshaft: shuffle at sqrt(k (1/40.4 + 1/135)) / (2 pi) = 2.9 Hz, the
# damping ratio c / (2 sqrt(k J1 J2 / (J1 + J2))) = 0.05. The spring network's highest
# natural frequency (the light axle against the wheel, 50 Hz) is far below
# sim.step_rate / 20 = 500 Hz.
# Scenario: config/drivelines/scenarios/launch_shuffle.yaml.
/**:
  ros__parameters:
    driveline:
      shafts: [engine, input, axle, wheel]
      clutches: [c]
      gears: [final]
      springs: [halfshaft]
    shafts:
      engine: {inertia: 0.25, damping: 0.02, initial_speed: 100.0}
      input: {inertia: 0.03}
      axle: {inertia: 0.1}
      wheel: {inertia: 135.0, damping: 2.0, quadratic_drag: 0.011}
    clutches:
      c: {base: engine, follower: input, thermal: {mass: 2000.0}}   # about 4.5 kg of steel
    gears:
      final: {base: input, follower: axle, ratio: 12.0}   # input speed = 12 x axle
    springs:   # [N m/rad], [N m s/rad]
      halfshaft: {base: axle, follower: wheel, stiffness: 10000.0, damping: 55.0}
