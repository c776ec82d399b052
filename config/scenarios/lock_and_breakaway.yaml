# Engage and lock, then ramp the drive torque until it beats the static limit and the
# clutch slips again; release at the end.
duration: 3.0
initial: {base_speed: 150.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 0.0], [0.05, 1000.0], [2.5, 1000.0], [2.6, 0.0]]
  drive_torque: [[0.0, 0.0], [1.0, 0.0], [2.0, 400.0]]
  load_torque: [[0.0, 5.0]]
