<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flexbeam_sim</name>
  <version>0.1.0</version>
  <description>Flexible beam on a rotating hub: exact modal solution, finite-difference simulation and ROS 2 nodes.</description>
  <!-- catkin_pkg rejects addresses it cannot parse, and colcon then silently
       builds a plain Python package without the ament index entry. -->
  <maintainer email="maintainer@example.com">flexbeam_sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>simulation_interfaces</exec_depend>
  <exec_depend>xacro</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <!-- The mcap library writes and reads the recordings; it comes from PyPI
       (pip install mcap) where rosdep has no key for it. -->
  <exec_depend>python3-mcap</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <!-- An MCAP reader independent of ours; from PyPI (pip install rosbags). -->
  <test_depend>python3-rosbags</test_depend>
  <!-- Dask runs the sweeps on a cluster (the scheduler option); optional at run time, imported
       only then; the executor's test runs it on a LocalCluster. -->
  <test_depend>python3-dask</test_depend>
  <test_depend>python3-distributed</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
