# For config/drivelines/dct.yaml: launch from rest in first (c1, odd gear), then a power-on
# upshift: the engine torque is handed over to c2 (even gear) while the output load resists;
# c1 releases as c2 closes, and for a moment both fight (a tie-up).
params: ../dct.yaml
duration: 1.5
inputs:
  c1/normal_force: [[0.0, 0.0], [0.1, 2500.0], [0.8, 2500.0], [0.9, 0.0]]
  c2/normal_force: [[0.0, 0.0], [0.75, 0.0], [0.9, 2500.0]]
  engine/torque: {step: {height: 120.0, start_time: 0.05}}
  output/torque: {sine: {amplitude: 5.0, frequency: 2.0, offset: -40.0}}
