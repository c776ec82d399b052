"""The clutch_sim node as ros2_control hardware: the controller manager loads
clutch_sim.ros2_control.xacro, whose JointStateTopicSystem sends the controllers' efforts to
the node in namespace /clutch and reads its joint_states back.

ros2 launch clutch_sim clutch_sim_ros2_control.launch.py

Needs ros2_control, ros2_controllers, joint_state_topic_hardware_interface, xacro and
robot_state_publisher (README: ros2_control: the plant as hardware).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.substitutions import Command, FindExecutable
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

CONTROLLERS = ("joint_state_broadcaster", "clutch_force_controller", "shaft_torque_controller")


def generate_launch_description():
    config = os.path.join(get_package_share_directory("clutch_sim"), "config", "ros2_control")
    # value_type=str: the URDF is passed as a string, not parsed as YAML.
    robot_description = ParameterValue(
        Command([FindExecutable(name="xacro"), " ",
                 os.path.join(config, "clutch_sim.ros2_control.xacro")]),
        value_type=str)
    controllers = os.path.join(config, "controllers.yaml")
    return LaunchDescription([
        # On Jazzy the controller manager reads the URDF from the /robot_description topic.
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             parameters=[{"robot_description": robot_description}]),
        # In the root namespace: its joint_state_broadcaster publishes /joint_states, apart
        # from the node's /clutch/joint_states that the plugin reads.
        Node(package="controller_manager", executable="ros2_control_node",
             parameters=[controllers], output="screen"),
        *[Node(package="controller_manager", executable="spawner", arguments=[name])
          for name in CONTROLLERS],
        Node(package="clutch_sim", executable="clutch_sim_node", name="clutch_sim",
             namespace="clutch", output="screen",
             parameters=[os.path.join(config, "clutch_sim.yaml")]),
    ])
