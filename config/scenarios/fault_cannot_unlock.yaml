# The fault (cannot_unlock, on the external trigger: config/faults_enabled.yaml) fires while
# locked; releasing the force no longer unlocks until the reset.
params: ../faults_enabled.yaml
duration: 2.0
initial: {base_speed: 100.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 800.0], [1.0, 800.0], [1.01, 0.0]]
events:
  - {time: 0.5, action: trigger_fault}
  - {time: 1.5, action: reset_fault}
