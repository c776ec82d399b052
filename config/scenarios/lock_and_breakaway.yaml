# Engage and lock; ramp the drive torque until the torque the follower needs beats the
# static limit (unlock near 1.8 s), drop it, and let the clutch lock again; release at the end.
duration: 3.0
initial: {base_speed: 150.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 0.0], [0.05, 1000.0], [2.7, 1000.0], [2.8, 0.0]]
  drive_torque: [[0.0, 0.0], [1.0, 0.0], [2.0, 200.0], [2.05, 0.0]]
  load_torque: [[0.0, 5.0]]
