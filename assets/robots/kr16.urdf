<?xml version="1.0"?>
<!--
  Anthropomorphic 6-DOF arm written from the published KUKA KR 16-2 dimensions
  (see README.md beside this file for provenance, frames and the hand-eye transform).
  Primitive visual and collision geometry; inertial data are plausible estimates.
  Joint limits are the data sheet's; effort (N m) and velocity (rad/s) are plausible.
-->
<robot name="kr16_2">
  <material name="kuka_orange"><color rgba="0.96 0.47 0.0 1.0"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1.0"/></material>

  <!-- W of thesis §6.2 (the "ground frame of the manipulator"): the base turned 180° about
       z, so that the thesis' poses (all at x < 0 in W) lie in front of the arm, where the
       ±185° range of A1 is centred (assets/robots/README.md, docs/results.md). -->
  <link name="world"/>
  <joint name="world-base_link" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/><parent link="world"/><child link="base_link"/>
  </joint>

  <link name="base_link">
    <inertial><origin xyz="0 0 0.15"/><mass value="80"/><inertia ixx="2.0" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/></inertial>
    <visual><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.25" length="0.3"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.25" length="0.3"/></geometry></collision>
  </link>

  <link name="link_1">
    <inertial><origin xyz="0.05 0 -0.2"/><mass value="60"/><inertia ixx="1.4" ixy="0" ixz="0" iyy="1.4" iyz="0" izz="1.2"/></inertial>
    <visual><origin xyz="0.05 0 -0.2"/><geometry><cylinder radius="0.2" length="0.35"/></geometry><material name="kuka_orange"/></visual>
    <collision><origin xyz="0.05 0 -0.2"/><geometry><cylinder radius="0.2" length="0.35"/></geometry></collision>
  </link>

  <link name="link_2">
    <inertial><origin xyz="0.34 0 0"/><mass value="40"/><inertia ixx="0.27" ixy="0" ixz="0" iyy="1.68" iyz="0" izz="1.68"/></inertial>
    <visual><origin xyz="0.34 0 0"/><geometry><box size="0.78 0.18 0.2"/></geometry><material name="kuka_orange"/></visual>
    <collision><origin xyz="0.225 0 0"/><geometry><box size="0.55 0.14 0.14"/></geometry></collision>
  </link>

  <link name="link_3">
    <inertial><origin xyz="0.1 0 -0.035"/><mass value="30"/><inertia ixx="0.2" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial>
    <visual><origin xyz="0.1 0 -0.035"/><geometry><box size="0.4 0.2 0.2"/></geometry><material name="kuka_orange"/></visual>
    <collision><origin xyz="0.1 0 -0.035"/><geometry><box size="0.4 0.2 0.2"/></geometry></collision>
  </link>

  <link name="link_4">
    <inertial><origin xyz="0.4 0 0"/><mass value="12"/><inertia ixx="0.04" ixy="0" ixz="0" iyy="0.27" iyz="0" izz="0.27"/></inertial>
    <visual><origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.08" length="0.5"/></geometry><material name="kuka_orange"/></visual>
    <collision><origin xyz="0.465 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.075" length="0.27"/></geometry></collision>
  </link>

  <link name="link_5">
    <inertial><origin xyz="0.06 0 0"/><mass value="4"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
    <visual><origin xyz="0.04 0 0"/><geometry><box size="0.16 0.12 0.12"/></geometry><material name="kuka_orange"/></visual>
    <collision><origin xyz="0.04 0 0"/><geometry><box size="0.16 0.12 0.12"/></geometry></collision>
  </link>

  <link name="link_6">
    <inertial><origin xyz="-0.01 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="-0.01 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.02"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.01 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.05" length="0.02"/></geometry></collision>
  </link>

  <!-- The end-effector frame E of thesis §6.2: KUKA's FLANGE frame, x out of the flange
       (the frame KUKA's controller reports poses of with a null tool). -->
  <link name="flange"/>
  <!-- The same flange with z out of it (the ROS-Industrial tool0). -->
  <link name="tool0"/>

  <!-- The camera: body (0.4 kg) and its optical frame (OpenCV: x right, y down, z forward). -->
  <link name="camera_link">
    <inertial><origin xyz="0 0 -0.03"/><mass value="0.4"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0003"/></inertial>
    <visual><origin xyz="0 0 -0.03"/><geometry><box size="0.06 0.05 0.07"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 -0.03"/><geometry><box size="0.06 0.05 0.07"/></geometry></collision>
  </link>

  <joint name="joint_a1" type="revolute">
    <origin xyz="0 0 0.675" rpy="0 0 0"/><parent link="base_link"/><child link="link_1"/>
    <axis xyz="0 0 -1"/><limit lower="-3.2288591161895095" upper="3.2288591161895095" effort="1500" velocity="2.7227136331111543"/>
  </joint>
  <joint name="joint_a2" type="revolute">
    <origin xyz="0.26 0 0" rpy="0 0 0"/><parent link="link_1"/><child link="link_2"/>
    <axis xyz="0 1 0"/><limit lower="-2.705260340591211" upper="0.6108652381980153" effort="2500" velocity="2.7227136331111543"/>
  </joint>
  <joint name="joint_a3" type="revolute">
    <origin xyz="0.68 0 0" rpy="0 0 0"/><parent link="link_2"/><child link="link_3"/>
    <axis xyz="0 1 0"/><limit lower="-2.2689280275926285" upper="2.6878070480712677" effort="1200" velocity="2.7227136331111543"/>
  </joint>
  <joint name="joint_a4" type="revolute">
    <origin xyz="0 0 -0.035" rpy="0 0 0"/><parent link="link_3"/><child link="link_4"/>
    <axis xyz="-1 0 0"/><limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="250" velocity="5.846852994181004"/>
  </joint>
  <joint name="joint_a5" type="revolute">
    <origin xyz="0.67 0 0" rpy="0 0 0"/><parent link="link_4"/><child link="link_5"/>
    <axis xyz="0 1 0"/><limit lower="-2.2689280275926285" upper="2.2689280275926285" effort="250" velocity="6.1959188445798685"/>
  </joint>
  <joint name="joint_a6" type="revolute">
    <origin xyz="0.158 0 0" rpy="0 0 0"/><parent link="link_5"/><child link="link_6"/>
    <axis xyz="-1 0 0"/><limit lower="-6.1086523819801535" upper="6.1086523819801535" effort="150" velocity="11.292280260403312"/>
  </joint>
  <joint name="joint_a6-flange" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/><parent link="link_6"/><child link="flange"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/><parent link="flange"/><child link="tool0"/>
  </joint>
  <!-- Hand-eye transform M_c^e of thesis (4.3). In E (= flange): R_c^e = I, t_c^e =
       (0.04, 0, 0.07) m: the camera sits on the side of the flange, 4 cm out along the
       flange normal (x of E) and 7 cm off its axis, looking along z of E. Written here in
       tool0 (= flange * Ry(90°)): R = Ry(-90°), t = (-0.07, 0, 0.04). -->
  <joint name="tool0-camera" type="fixed">
    <origin xyz="-0.07 0 0.04" rpy="0 -1.5707963267948966 0"/><parent link="tool0"/><child link="camera_link"/>
  </joint>
</robot>
