# For config/actuators/electromechanical_dry_clutch.yaml: the base spins at 200 rad/s, the
# follower stands (as config/scenarios/engagement.yaml). The travel command ramps from rest
# through the kiss point (2 mm, reached at about 0.25 s) to 4 mm (about 1100 N): the clutch
# slips, heats up and locks.
params: ../electromechanical_dry_clutch.yaml
duration: 1.0
initial: {base_speed: 200.0, follower_speed: 0.0, locked: false}
inputs:
  position_command: [[0.0, 0.0], [0.05, 0.0], [0.45, 0.004]]
