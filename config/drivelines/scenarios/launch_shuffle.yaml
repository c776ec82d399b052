# For config/drivelines/launch_shuffle.yaml: the launch of scenarios/launch.yaml, the clutch
# closed faster (0.5 s). The engine pulls 150 N m from 0.1 s; the clutch slips, heats and
# locks with the car rolling; the torque step at the lock sets the car shuffling on the
# halfshaft (its torque swings at about 2.9 Hz) and the damping lets it die out.
params: ../launch_shuffle.yaml
duration: 3.0
inputs:
  engine/torque: {step: {height: 150.0, start_time: 0.1}}
  c/normal_force: [[0.0, 0.0], [0.2, 0.0], [0.7, 3000.0]]
