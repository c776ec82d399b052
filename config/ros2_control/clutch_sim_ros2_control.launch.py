"""The clutch_sim node as ros2_control hardware: the controller manager loads the URDF of the
clutch's actuator, whose JointStateTopicSystem sends the controllers' commands to the node in
namespace /clutch and reads its joint_states back.

ros2 launch clutch_sim clutch_sim_ros2_control.launch.py [actuator:=hydraulic|electromechanical]

actuator (the node's actuator.model, default ideal): an ideal or hydraulic actuator joint
takes an effort (normal force N, pressure Pa), an electromechanical one a position (its
travel, m). Needs ros2_control, ros2_controllers, joint_state_topic_hardware_interface, xacro
and robot_state_publisher (docs/ros2_control.md).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import Command, FindExecutable, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

# The sets of files of this folder: (URDF, controllers, node parameters, the controllers
# to spawn).
FILE_SETS = {
    "effort": ("clutch_sim.ros2_control.xacro", "controllers.yaml", "clutch_sim.yaml",
               ("joint_state_broadcaster", "clutch_force_controller",
                "shaft_torque_controller")),
    "electromechanical": ("clutch_sim_electromechanical.ros2_control.xacro",
                          "controllers_electromechanical.yaml",
                          "clutch_sim_electromechanical.yaml",
                          ("joint_state_broadcaster", "clutch_travel_controller",
                           "shaft_torque_controller")),
}
# actuator:= -> its set.
ACTUATORS = {"ideal": "effort", "hydraulic": "effort", "electromechanical": "electromechanical"}


def launch_setup(context):
    actuator = LaunchConfiguration("actuator").perform(context)
    urdf, controllers, node_parameters, spawned = FILE_SETS[ACTUATORS[actuator]]
    config = os.path.join(get_package_share_directory("clutch_sim"), "config", "ros2_control")
    # value_type=str: the URDF is passed as a string, not parsed as YAML.
    robot_description = ParameterValue(
        Command([FindExecutable(name="xacro"), " ", os.path.join(config, urdf)]),
        value_type=str)
    return [
        # On Jazzy the controller manager reads the URDF from the /robot_description topic.
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             parameters=[{"robot_description": robot_description}]),
        # In the root namespace: its joint_state_broadcaster publishes /joint_states, apart
        # from the node's /clutch/joint_states that the plugin reads.
        Node(package="controller_manager", executable="ros2_control_node",
             parameters=[os.path.join(config, controllers)], output="screen"),
        *[Node(package="controller_manager", executable="spawner", arguments=[name])
          for name in spawned],
        Node(package="clutch_sim", executable="clutch_sim_node", name="clutch_sim",
             namespace="clutch", output="screen",
             parameters=[os.path.join(config, node_parameters),
                         {"actuator.model": actuator}]),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("actuator", default_value="ideal", choices=list(ACTUATORS),
                              description="the clutch's actuator.model: ideal or hydraulic "
                                          "(effort command), electromechanical (position)"),
        OpaqueFunction(function=launch_setup),
    ])
