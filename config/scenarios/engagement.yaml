# Default engagement: the base spins at 200 rad/s, the follower stands; the normal force
# ramps to 1500 N and the clutch slips, heats up and locks.
duration: 1.0
initial: {base_speed: 200.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 0.0], [0.1, 0.0], [0.3, 1500.0]]
