<?xml version="1.0"?>
<!-- The cone clutch as ros2_control hardware: the clutch_sim node in namespace /clutch is the
     plant, JointStateTopicSystem carries the commands to it and its joint_states back.
     Joint names are the node's joints.* defaults; the order of the joints in <ros2_control>
     is the order of the efforts the plugin sends, so joints.effort_command_joints in
     clutch_sim.yaml lists them in this order. Every joint takes an effort: this serves the
     ideal actuator (normal force) and the hydraulic one (pressure); an electromechanical
     actuator takes a position (clutch_sim_electromechanical.ros2_control.xacro). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="clutch_sim">
  <!-- The node's own limits.* and actuator.hydraulic.* defaults: a controller manager that
       enforces command limits (enforce_command_limits) clips nothing the plant would
       accept. -->
  <xacro:property name="max_torque" value="1.0e6"/>  <!-- N m, limits.max_torque -->
  <xacro:property name="max_force" value="1.0e6"/>   <!-- N, limits.max_force -->
  <xacro:property name="max_speed" value="1.0e5"/>   <!-- rad/s, limits.max_speed -->
  <xacro:property name="max_pressure" value="3.0e6"/> <!-- Pa, actuator.hydraulic.max_pressure -->
  <!-- The actuator's effort: a force (N), or with a hydraulic actuator a pressure (Pa). -->
  <xacro:property name="max_actuator_effort" value="${max(max_force, max_pressure)}"/>

  <link name="housing"/>
  <link name="base_shaft_link"/>
  <link name="follower_shaft_link"/>
  <link name="actuator_link"/>

  <joint name="base_shaft" type="continuous">
    <parent link="housing"/>
    <child link="base_shaft_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="${max_torque}" velocity="${max_speed}"/>
  </joint>
  <joint name="follower_shaft" type="continuous">
    <parent link="housing"/>
    <child link="follower_shaft_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="${max_torque}" velocity="${max_speed}"/>
  </joint>
  <!-- The shift linkage: position and speed along the shaft axis (m, m/s); its travel is
       millimetres, the +-1 m limits only what a prismatic joint must declare. -->
  <joint name="clutch_actuator" type="prismatic">
    <parent link="housing"/>
    <child link="actuator_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" effort="${max_actuator_effort}" velocity="${max_speed}"/>
  </joint>

  <!-- Literal values only in this block (no xacro expressions): the unit test reads it as
       plain XML. To run controllers against mock_components/GenericSystem instead, swap the
       plugin and drop its three parameters. -->
  <ros2_control name="clutch_sim" type="system">
    <hardware>
      <plugin>joint_state_topic_hardware_interface/JointStateTopicSystem</plugin>
      <param name="joint_commands_topic">/clutch/joint_commands</param>
      <param name="joint_states_topic">/clutch/joint_states</param>
      <!-- The plugin skips a cycle while the summed |state - command| stays at or below the
           threshold (before 1.1.0 it sums position interfaces only, so effort-only joints
           would never be sent): -1 sends the commands every cycle. -->
      <param name="trigger_joint_command_threshold">-1</param>
    </hardware>
    <!-- initial_value 0: until a controller commands, the plugin sends 0 (an unset command
         interface is NaN, which the node rejects). Effort: drive torque (N m). -->
    <joint name="base_shaft">
      <command_interface name="effort">
        <param name="initial_value">0.0</param>
      </command_interface>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
    <!-- Effort: external torque on the follower along positive rotation (-load_torque). -->
    <joint name="follower_shaft">
      <command_interface name="effort">
        <param name="initial_value">0.0</param>
      </command_interface>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
    <!-- Effort: normal force (N; the shift force with geometry.shift_linkage_control:
         conserving_port), or with actuator.model: hydraulic the pressure command (Pa). -->
    <joint name="clutch_actuator">
      <command_interface name="effort">
        <param name="initial_value">0.0</param>
      </command_interface>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
  </ros2_control>
</robot>
