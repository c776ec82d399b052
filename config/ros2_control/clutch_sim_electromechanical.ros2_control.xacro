<?xml version="1.0"?>
<!-- The cone clutch with an electromechanical actuator (actuator.model: electromechanical) as
     ros2_control hardware: as clutch_sim.ros2_control.xacro, but the actuator joint takes
     its travel as a position command. JointStateTopicSystem sends one effort per joint with
     an effort command interface and one position per joint with a position command
     interface, each in the order of the joints in <ros2_control>: joints.effort_command_joints
     and joints.position_command_joints in clutch_sim_electromechanical.yaml list them in this
     order. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="clutch_sim">
  <!-- The node's own limits.* and actuator.electromechanical.* defaults: a controller manager
       that enforces command limits (enforce_command_limits) clips nothing the plant would
       accept. -->
  <xacro:property name="max_torque" value="1.0e6"/>  <!-- N m, limits.max_torque -->
  <xacro:property name="max_force" value="1.0e6"/>   <!-- N, limits.max_force -->
  <xacro:property name="max_speed" value="1.0e5"/>   <!-- rad/s, limits.max_speed -->
  <!-- m, actuator.electromechanical.max_travel: the plant takes |travel| up to it. -->
  <xacro:property name="max_travel" value="0.006"/>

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
  <!-- The servo's travel along the shaft axis (m, m/s). The velocity limit is no servo
       speed (actuator.electromechanical.max_speed limits that in the plant): a manager that
       enforced it would ramp the travel commands. -->
  <joint name="clutch_actuator" type="prismatic">
    <parent link="housing"/>
    <child link="actuator_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="${-max_travel}" upper="${max_travel}" effort="${max_force}"
           velocity="${max_speed}"/>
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
           threshold (before 1.1.0 over position interfaces only): an actuator settled at
           its travel command would hold back the shaft efforts too. -1 sends the commands
           every cycle. -->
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
    <!-- Position: the travel command (m, the node's position_command; 0: retracted). Its
         states: the travel, its speed and the normal force (N). -->
    <joint name="clutch_actuator">
      <command_interface name="position">
        <param name="initial_value">0.0</param>
      </command_interface>
      <state_interface name="position"/>
      <state_interface name="velocity"/>
      <state_interface name="effort"/>
    </joint>
  </ros2_control>
</robot>
