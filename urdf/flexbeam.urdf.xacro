<?xml version="1.0"?>
<!--
  The flexible arm of flexbeam_sim: a rigid hub turning one beam in the
  horizontal plane (z up, the hub axis), the beam as `segments` rigid pieces.

  Made from a scene by flexbeam_sim.sim.description.robot_description(),
  which passes every argument below from the scene file, so that one scene
  describes the simulation and the robot; the defaults are the thesis beam
  (config/beam_thesis.yaml), so that `xacro flexbeam.urdf.xacro` alone gives
  a valid URDF too.

  Joints (all about or along a link's own axes):
    world -> base_link        fixed
    base_link -> hub_link     `hub`, continuous about z: the hub angle
    hub_link -> beam_1        at the clamp (hub radius out along x):
      beam_bend_i             revolute about z: segment i's turn from segment i-1
      beam_stretch_i          prismatic along x at the segment's end: how much the
                              chord of segment i is longer than L / segments
                              (the linear beam model keeps each point's distance
                              along the beam, so the chord between two points
                              grows to second order in the slope)
    beam_K_end -> tip_link    fixed: the beam's end
    tip_link -> payload_link  fixed, where the scene has a payload
  With segments 0 the beam is one rigid link fixed to the hub.
  The simulator computes the beam joints from its deformed centre line
  (flexbeam_sim/sim/description.py) and publishes them on joint_states.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="flexbeam">
  <xacro:arg name="segments" default="10"/>
  <xacro:arg name="length" default="0.762"/>
  <xacro:arg name="hub_radius" default="0.09525"/>
  <xacro:arg name="hub_inertia" default="1.7628e-3"/>
  <xacro:arg name="density" default="2710.0"/>
  <xacro:arg name="area" default="1.613e-5"/>
  <xacro:arg name="thickness" default="8.467e-4"/>
  <xacro:arg name="height" default="1.905e-2"/>
  <xacro:arg name="payload_mass" default="0.0"/>
  <xacro:arg name="payload_inertia" default="0.0"/>

  <xacro:property name="K" value="${int($(arg segments))}"/>
  <xacro:property name="L" value="${float($(arg length))}"/>
  <xacro:property name="r0" value="${float($(arg hub_radius))}"/>
  <xacro:property name="Ih" value="${float($(arg hub_inertia))}"/>
  <xacro:property name="b" value="${float($(arg thickness))}"/>
  <xacro:property name="H" value="${float($(arg height))}"/>
  <xacro:property name="pieces" value="${max(K, 1)}"/>
  <xacro:property name="piece" value="${L / pieces}"/>
  <xacro:property name="piece_mass" value="${float($(arg density)) * float($(arg area)) * piece}"/>
  <xacro:property name="mp" value="${float($(arg payload_mass))}"/>
  <xacro:property name="Ip" value="${float($(arg payload_inertia))}"/>

  <material name="hub_grey"><color rgba="0.35 0.35 0.4 1.0"/></material>
  <material name="beam_grey"><color rgba="0.55 0.6 0.7 1.0"/></material>
  <material name="payload_red"><color rgba="0.8 0.25 0.2 1.0"/></material>

  <link name="world"/>
  <link name="base_link"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
  </joint>

  <!-- The hub as a uniform disc of the scene's inertia about z, as high as the beam. -->
  <link name="hub_link">
    <visual>
      <geometry><cylinder radius="${r0}" length="${H}"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <xacro:if value="${Ih > 0.0 and r0 > 0.0}">
      <xacro:property name="hub_mass" value="${2.0 * Ih / r0 ** 2}"/>
      <inertial>
        <mass value="${hub_mass}"/>
        <inertia ixx="${hub_mass * (3.0 * r0 ** 2 + H ** 2) / 12.0}" ixy="0" ixz="0"
                 iyy="${hub_mass * (3.0 * r0 ** 2 + H ** 2) / 12.0}" iyz="0" izz="${Ih}"/>
      </inertial>
    </xacro:if>
  </link>
  <joint name="hub" type="continuous">
    <parent link="base_link"/>
    <child link="hub_link"/>
    <axis xyz="0 0 1"/>
  </joint>

  <!-- Segment i: a box L / segments long from its root, the beam's cross-section. -->
  <xacro:macro name="piece_link" params="i">
    <link name="beam_${i}">
      <visual>
        <origin xyz="${piece / 2.0} 0 0"/>
        <geometry><box size="${piece} ${b} ${H}"/></geometry>
        <material name="beam_grey"/>
      </visual>
      <inertial>
        <origin xyz="${piece / 2.0} 0 0"/>
        <mass value="${piece_mass}"/>
        <inertia ixx="${piece_mass * (b ** 2 + H ** 2) / 12.0}" ixy="0" ixz="0"
                 iyy="${piece_mass * (piece ** 2 + H ** 2) / 12.0}" iyz="0"
                 izz="${piece_mass * (piece ** 2 + b ** 2) / 12.0}"/>
      </inertial>
    </link>
  </xacro:macro>

  <!-- Passive joints: nothing drives them, so their effort and velocity limits are 0. -->
  <xacro:macro name="segment" params="i">
    <xacro:piece_link i="${i}"/>
    <link name="beam_${i}_end"/>
    <joint name="beam_bend_${i}" type="revolute">
      <xacro:if value="${i == 1}">
        <parent link="hub_link"/>
        <origin xyz="${r0} 0 0"/>
      </xacro:if>
      <xacro:unless value="${i == 1}">
        <parent link="beam_${i - 1}_end"/>
      </xacro:unless>
      <child link="beam_${i}"/>
      <axis xyz="0 0 1"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="0" velocity="0"/>
    </joint>
    <joint name="beam_stretch_${i}" type="prismatic">
      <parent link="beam_${i}"/>
      <child link="beam_${i}_end"/>
      <origin xyz="${piece} 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="0" upper="${piece}" effort="0" velocity="0"/>
    </joint>
    <xacro:if value="${i &lt; K}">
      <xacro:segment i="${i + 1}"/>
    </xacro:if>
  </xacro:macro>

  <xacro:if value="${K > 0}">
    <xacro:segment i="1"/>
    <joint name="tip" type="fixed">
      <parent link="beam_${K}_end"/>
      <child link="tip_link"/>
    </joint>
  </xacro:if>
  <xacro:unless value="${K > 0}">
    <xacro:piece_link i="1"/>
    <joint name="beam_clamp" type="fixed">
      <parent link="hub_link"/>
      <child link="beam_1"/>
      <origin xyz="${r0} 0 0"/>
    </joint>
    <joint name="tip" type="fixed">
      <parent link="beam_1"/>
      <child link="tip_link"/>
      <origin xyz="${L} 0 0"/>
    </joint>
  </xacro:unless>
  <link name="tip_link"/>

  <!-- The scene's tip payload: a point mass with its own inertia about z. -->
  <xacro:if value="${mp > 0.0}">
    <link name="payload_link">
      <visual>
        <geometry><sphere radius="${max(H, b) / 2.0}"/></geometry>
        <material name="payload_red"/>
      </visual>
      <inertial>
        <mass value="${mp}"/>
        <inertia ixx="${Ip}" ixy="0" ixz="0" iyy="${Ip}" iyz="0" izz="${Ip}"/>
      </inertial>
    </link>
    <joint name="payload" type="fixed">
      <parent link="tip_link"/>
      <child link="payload_link"/>
    </joint>
  </xacro:if>
</robot>
