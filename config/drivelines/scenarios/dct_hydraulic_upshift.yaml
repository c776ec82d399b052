# For config/drivelines/dct_hydraulic.yaml: dct_upshift.yaml through the valve pressures.
# Launch from rest in first: c1 gets a fill pulse (8 bar, 50 ms) and a hold just above its
# kiss pressure (1.3 bar) that completes the fill, then its pressure ramps to 26 bar (about
# 2500 N). Power-on upshift to second: c2 is filled ahead of the shift and pressed to 26 bar
# as c1 is vented; for a moment both fight (a tie-up), then c2 holds to the end.
params: ../dct_hydraulic.yaml
duration: 1.5
inputs:
  c1/pressure_command: [[0.0, 0.0], [0.001, 8.0e+5], [0.05, 8.0e+5], [0.051, 2.0e+5],
                        [0.08, 2.0e+5], [0.2, 2.6e+6], [0.8, 2.6e+6], [0.9, 0.0]]
  c2/pressure_command: [[0.0, 0.0], [0.65, 0.0], [0.651, 8.0e+5], [0.7, 8.0e+5],
                        [0.701, 2.0e+5], [0.75, 2.0e+5], [0.9, 2.6e+6]]
  engine/torque: {step: {height: 120.0, start_time: 0.05}}
  output/torque: {sine: {amplitude: 5.0, frequency: 2.0, offset: -40.0}}
