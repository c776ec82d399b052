# ros2_control controllers for clutch_sim.ros2_control.xacro: the controller manager runs at
# the node's sim.publish_rate (1 kHz). Every effort command interface is claimed by exactly
# one forward controller, so the plugin never sends a value no controller owns.
#   ros2 topic pub --once /clutch_force_controller/commands std_msgs/msg/Float64MultiArray \
#     "{data: [1500.0]}"                       # N (a hydraulic actuator's: Pa, e.g. 8.0e5)
#   ros2 topic pub --once /shaft_torque_controller/commands std_msgs/msg/Float64MultiArray \
#     "{data: [50.0, -20.0]}"                  # N m: drive torque, external follower torque
controller_manager:
  ros__parameters:
    update_rate: 1000  # Hz
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    clutch_force_controller:
      type: forward_command_controller/ForwardCommandController
    shaft_torque_controller:
      type: forward_command_controller/ForwardCommandController

clutch_force_controller:
  ros__parameters:
    joints: [clutch_actuator]
    interface_name: effort

shaft_torque_controller:
  ros__parameters:
    joints: [base_shaft, follower_shaft]
    interface_name: effort
