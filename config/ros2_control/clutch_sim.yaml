# clutch_sim node parameters for the ros2_control setup of this folder: the node is the
# hardware of JointStateTopicSystem (clutch_sim.ros2_control.xacro). Every other parameter
# keeps its default (config/cone_clutch.yaml lists them); the joint names too, and
# actuator.model: ideal, the actuator's effort a normal force (N). With actuator.model:
# hydraulic (the launch file's actuator:=hydraulic sets it) the same effort is the pressure
# command (Pa); an electromechanical actuator has clutch_sim_electromechanical.yaml.
# '/**' and not 'clutch_sim': the node runs in namespace /clutch, where a bare node name
# would not match it.
/**:
  ros__parameters:
    sim:
      mode: realtime  # the plant keeps wall time; the controller manager runs on its own
    joints:
      # The joints with an effort command interface, in the order of the <ros2_control>
      # block: the plugin sends one effort per listed joint, in this order.
      effort_command_joints: [base_shaft, follower_shaft, clutch_actuator]
      # The plugin keeps the last state of a joint the message lacks: publish the actuator.
      publish_actuator: true
