<?xml version="1.0"?>
<!--
  The hub of flexbeam_sim driven by ros2_control through topics, with
  topic_based_ros2_control's TopicBasedSystem (the way ros2_control drives
  Isaac Sim): it publishes sensor_msgs/JointState commands on
  joint_commands_topic at the controller manager's update_rate and reads the
  simulator's joint_states_topic.

  Include it from a robot description and call the macro:
    <xacro:include filename="$(find flexbeam_sim)/urdf/flexbeam.ros2_control.xacro"/>
    <xacro:flexbeam_ros2_control command_interface="position"/>
  Processed on its own with standalone:=true it is a complete robot (a world
  link, the revolute joint hub, the hub link) for the ros2_control launch.

  One command interface only (command_interface: position, velocity or
  effort): TopicBasedSystem sends every declared command interface in every
  message, whichever controller claims one, and the simulator takes one
  field per message (flexbeam_sim/sim/joint_commands.py).
  trigger_joint_command_threshold -1: TopicBasedSystem's threshold compares
  positions only, so with a velocity or effort interface and the hub at rest
  it would never send a command.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="flexbeam">
  <xacro:macro name="flexbeam_ros2_control" params="command_interface:=position
      joint_commands_topic:=/flexbeam/joint_commands joint_states_topic:=/flexbeam/joint_states">
    <ros2_control name="flexbeam" type="system">
      <hardware>
        <plugin>topic_based_ros2_control/TopicBasedSystem</plugin>
        <param name="joint_commands_topic">${joint_commands_topic}</param>
        <param name="joint_states_topic">${joint_states_topic}</param>
        <param name="trigger_joint_command_threshold">-1</param>
      </hardware>
      <joint name="hub">
        <command_interface name="${command_interface}"/>
        <state_interface name="position">
          <param name="initial_value">0.0</param>
        </state_interface>
        <state_interface name="velocity"/>
        <state_interface name="effort"/>
      </joint>
    </ros2_control>
  </xacro:macro>

  <xacro:arg name="standalone" default="false"/>
  <xacro:arg name="command_interface" default="position"/>
  <xacro:if value="$(arg standalone)">
    <link name="world"/>
    <link name="hub_link"/>
    <joint name="hub" type="revolute">
      <parent link="world"/>
      <child link="hub_link"/>
      <axis xyz="0 0 1"/>
      <limit lower="-1000" upper="1000" effort="10000" velocity="1000"/>
    </joint>
    <xacro:flexbeam_ros2_control command_interface="$(arg command_interface)"/>
  </xacro:if>
</robot>
