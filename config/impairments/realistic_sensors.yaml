# The default clutch as a controller meets it on a vehicle (docs/impairments.md): speeds
# from toothed wheels (a 0.2 rad/s bias, 0.5 rad/s of noise, quantised to 1 rpm), a torque
# estimate updated every 10 ms and 5 ms late, and a 2 ms command link losing 0.1 % of the
# normal force commands. Everything else is the default clutch (config/cone_clutch.yaml).
# The node: clutch_sim_node --ros-args --params-file this; headless: clutch-sim simulate
# --params this --scenario S --csv OUT.csv. The example controller meets them when told
# (docs/engagement_controller.md: With impaired signals).
/**:
  ros__parameters:
    impairments:
      names: [base_speed_sensor, follower_speed_sensor, torque_estimate, force_link]
      base_speed_sensor: {topic: joint_states, field: velocity, joint: base_shaft, bias: 0.2,
                          noise_std: 0.5, quantization: 0.10471975511965977, seed: 1}
      follower_speed_sensor: {topic: joint_states, field: velocity, joint: follower_shaft,
                              bias: 0.2, noise_std: 0.5, quantization: 0.10471975511965977,
                              seed: 2}
      torque_estimate: {topic: clutch_torque, field: data, hold_periods: 10, delay: 0.005,
                        seed: 3}
      force_link: {topic: normal_force, delay: 0.002, drop_rate: 0.001, seed: 4}
      publish_truth: false
