# For config/drivelines/chain.yaml: the clutches close one after another under engine
# torque, then c2 opens again and the engine runs the first two shafts alone.
params: ../chain.yaml
duration: 2.0
inputs:
  engine/torque: [[0.0, 40.0]]
  c1/normal_force: [[0.0, 0.0], [0.05, 2000.0]]
  c2/normal_force: [[0.0, 0.0], [0.3, 0.0], [0.35, 2000.0], [1.5, 2000.0], [1.55, 0.0]]
  c3/normal_force: [[0.0, 0.0], [0.6, 0.0], [0.65, 2000.0]]
