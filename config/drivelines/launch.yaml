# A launch: the engine drives the gearbox input through clutch c; the gearbox and final drive
# (one ratio, 12) drive the vehicle, whose inertia is the car's mass reflected at the wheels
# (1500 kg at a 0.3 m radius) and whose torque is the rolling and air resistance there.
# Every clutch takes the top-level sections and overrides only what differs.
/**:
  ros__parameters:
    driveline:
      shafts: [engine, input, vehicle]
      clutches: [c]
      gears: [final]
    shafts:
      engine: {inertia: 0.25, damping: 0.02, initial_speed: 100.0}
      input: {inertia: 0.03}
      vehicle: {inertia: 135.0, torque: -60.0}
    clutches:
      c: {base: engine, follower: input, thermal: {mass: 2000.0}}   # about 4.5 kg of steel
    gears:
      final: {base: input, follower: vehicle, ratio: 12.0}   # input speed = 12 x vehicle
