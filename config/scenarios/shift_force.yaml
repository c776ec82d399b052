# The shift force closes the clearance, presses the ring and is released (the shift linkage
# of config/conserving_port.yaml).
params: ../conserving_port.yaml
duration: 1.0
initial: {base_speed: 200.0, follower_speed: 0.0, locked: false}
inputs:
  shift_force: [[0.0, 0.0], [0.05, 0.0], [0.25, 1500.0], [0.8, 1500.0], [0.85, -200.0]]
