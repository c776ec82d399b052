# For config/drivelines/freewheel_upshift.yaml: a launch from rest in low, the freewheel
# f_low holding the ring against the sun's 150 N m, then an upshift at 1.2 s by applying
# c_high alone: it drags the ring forward, f_low lets go by itself (no command ever reaches
# it), the sun slows down to the carrier's speed and c_high locks: direct drive to the end.
params: ../freewheel_upshift.yaml
duration: 2.5
inputs:
  sun/torque: [[0.0, 150.0]]
  c_high/normal_force: [[0.0, 0.0], [1.2, 0.0], [1.35, 3000.0]]
