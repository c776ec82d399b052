# For config/drivelines/planetary_two_speed.yaml: a launch from rest in low on 150 N m at the
# sun, b_low holding the ring (its reaction, 1.5 x what the sun passes on to the gear set,
# about 150 N m, well within the brake's 320 N m at 3000 N), then a power-on upshift: c_high
# is applied from 1.15 s while b_low is released from 1.2 s (the brake-to-clutch handover).
# For a moment both hold (a short tie-up), then the brake lets go, the ring runs up, the sun
# slows down to the carrier's speed and c_high locks: direct drive to the end.
params: ../planetary_two_speed.yaml
duration: 2.5
inputs:
  sun/torque: [[0.0, 150.0]]
  b_low/normal_force: [[0.0, 3000.0], [1.2, 3000.0], [1.3, 0.0]]
  c_high/normal_force: [[0.0, 0.0], [1.15, 0.0], [1.3, 3000.0]]
