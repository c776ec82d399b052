# For config/actuators/hydraulic_wet_clutch.yaml: the base spins at 200 rad/s, the follower
# stands (as config/scenarios/engagement.yaml). A fill pulse of 8 bar for 50 ms strokes the
# piston most of the way to the pack; a hold at 2 bar, just above the kiss pressure (1.3 bar),
# completes the fill without a torque spike (the kiss point is reached at about 0.134 s). The
# command then ramps to 16 bar (about 1470 N): the clutch slips, heats up and locks.
params: ../hydraulic_wet_clutch.yaml
duration: 1.0
initial: {base_speed: 200.0, follower_speed: 0.0, locked: false}
inputs:
  pressure_command: [[0.0, 0.0], [0.05, 0.0], [0.051, 8.0e+5], [0.1, 8.0e+5],
                     [0.101, 2.0e+5], [0.15, 2.0e+5], [0.45, 1.6e+6]]
