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
  <!-- the URDF is made with xacro; the launch starts robot_state_publisher -->
  <exec_depend>xacro</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>

  <!-- Every key here is one rosdep resolves for Jazzy on Ubuntu (test/rosdistro_keys.txt,
       checked by test/test_package.py). The mcap library, which writes and reads the
       recordings, has no key: pip install mcap (README). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <!-- An MCAP reader independent of ours (rosdep installs it with pip). -->
  <test_depend>python3-rosbags-pip</test_depend>
  <!-- The tests' forward kinematics through the URDF (rosdep installs it with pip). -->
  <test_depend>python3-yourdfpy-pip</test_depend>
  <!-- Dask runs the sweeps on a cluster (the scheduler option); optional at run time, imported
       only then; the executor's test runs it on a LocalCluster. No rosdep key:
       pip install dask distributed (README). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
