<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>clutch_sim</name>
  <version>0.1.0</version>
  <description>Cone clutch plant simulator (Simscape Driveline Cone Clutch semantics) for controller-in-the-loop testing, with MCAP recording.</description>
  <maintainer email="dev@clutch-sim.local">clutch_sim developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the node, the CLI and the launch file import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python libraries with rosdep keys. -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- The CLI's progress bars. -->
  <exec_depend>python3-tqdm</exec_depend>
  <!-- The sweep's process pool: a dead or hung worker fails only its run (docs/sweeps.md). -->
  <exec_depend>python3-pebble</exec_depend>
  <!-- The test kit's pytest plugin (msg_adapters.pytest_plugin) ships with the package. -->
  <exec_depend>python3-pytest</exec_depend>
  <!-- A pip key: brings mcap (bag reading), which brings zstandard and lz4 (chunk
       compression). Those three have no rosdep keys of their own; the README's install
       steps pip-install them explicitly as well. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-scipy</test_depend>
  <!-- rosbags (an independent bag reader the tests check against) has no rosdep key: pip. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
