# Run with faults.enabled: true, faults.behavior: cannot_unlock, faults.trigger: external.
# The fault fires while locked; releasing the force no longer unlocks until the reset.
duration: 2.0
initial: {base_speed: 100.0, follower_speed: 0.0, locked: false}
inputs:
  normal_force: [[0.0, 800.0], [1.0, 800.0], [1.01, 0.0]]
events:
  - {time: 0.5, action: trigger_fault}
  - {time: 1.5, action: reset_fault}
