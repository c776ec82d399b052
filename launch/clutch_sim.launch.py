"""Start the clutch_sim node in namespace /clutch with the shipped parameters.

ros2 launch clutch_sim clutch_sim.launch.py [params_file:=...] [mode:=lockstep]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory("clutch_sim"), "config",
                                  "cone_clutch.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS 2 parameters file for the clutch_sim node"),
        DeclareLaunchArgument("mode", default_value="realtime",
                              description="sim.mode: realtime or lockstep"),
        Node(package="clutch_sim", executable="clutch_sim_node", name="clutch_sim",
             namespace="clutch", output="screen",
             parameters=[LaunchConfiguration("params_file"),
                         {"sim.mode": LaunchConfiguration("mode")}]),
    ])
