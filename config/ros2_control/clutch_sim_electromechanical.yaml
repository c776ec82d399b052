# clutch_sim node parameters for the electromechanical ros2_control setup of this folder: the
# node is the hardware of JointStateTopicSystem (clutch_sim_electromechanical.ros2_control.xacro).
# Every other parameter keeps its default (config/cone_clutch.yaml lists them); the joint
# names and actuator.electromechanical.* too (the URDF's travel limits are max_travel's).
# '/**' and not 'clutch_sim': the node runs in namespace /clutch, where a bare node name
# would not match it.
/**:
  ros__parameters:
    sim:
      mode: realtime  # the plant keeps wall time; the controller manager runs on its own
    actuator:
      model: electromechanical  # takes a travel (m), position_command
    joints:
      # The joints with an effort command interface, in the order of the <ros2_control>
      # block: the plugin sends one effort per listed joint, in this order. Not the actuator:
      # a joint takes one command.
      effort_command_joints: [base_shaft, follower_shaft]
      # Likewise the joints with a position command interface, one position each: the
      # actuator's travel (the default with an electromechanical actuator, listed to match).
      position_command_joints: [clutch_actuator]
      # The plugin keeps the last state of a joint the message lacks: publish the actuator.
      publish_actuator: true
