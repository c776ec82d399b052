# For config/drivelines/launch.yaml: the engine pulls 150 N m from 0.1 s while the clutch
# closes over 0.9 s; it slips, heats and locks with the car rolling.
params: ../launch.yaml
duration: 3.0
inputs:
  engine/torque: {step: {height: 150.0, start_time: 0.1}}
  c/normal_force: [[0.0, 0.0], [0.2, 0.0], [1.1, 3000.0]]
