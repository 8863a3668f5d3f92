<?xml version="1.0"?>
<!-- A 7-DOF test arm with the joint layout of a KUKA LBR iiwa 7 (axes z y z y z y z),
     cylinders for links, written for the tests (not a published model). -->
<robot name="seven_dof">
  <link name="base"><collision><origin xyz="0 0 0.078"/><geometry><cylinder radius="0.1" length="0.1575"/></geometry></collision></link>
  <link name="l1">
    <inertial><origin xyz="0 0 0.1013"/><mass value="4.0"/><inertia ixx="0.01727" ixy="0" ixz="0" iyy="0.01727" iyz="0" izz="0.00720"/></inertial>
    <collision><origin xyz="0 0 0.1013"/><geometry><cylinder radius="0.06" length="0.2025"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" effort="176" velocity="1.71"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0 0 0.1022"/><mass value="4.0"/><inertia ixx="0.01754" ixy="0" ixz="0" iyy="0.01754" iyz="0" izz="0.00720"/></inertial>
    <collision><origin xyz="0 0 0.1022"/><geometry><cylinder radius="0.06" length="0.2045"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="176" velocity="1.71"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0 0 0.0978"/><mass value="3.0"/><inertia ixx="0.01226" ixy="0" ixz="0" iyy="0.01226" iyz="0" izz="0.00540"/></inertial>
    <collision><origin xyz="0 0 0.0978"/><geometry><cylinder radius="0.06" length="0.1955"/></geometry></collision>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" effort="110" velocity="1.75"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0 0 0.1077"/><mass value="2.7"/><inertia ixx="0.01288" ixy="0" ixz="0" iyy="0.01288" iyz="0" izz="0.00486"/></inertial>
    <collision><origin xyz="0 0 0.1077"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry></collision>
  </link>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0 0 0.1955" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="110" velocity="2.27"/>
  </joint>
  <link name="l5">
    <inertial><origin xyz="0 0 0.0922"/><mass value="1.7"/><inertia ixx="0.00635" ixy="0" ixz="0" iyy="0.00635" iyz="0" izz="0.00306"/></inertial>
    <collision><origin xyz="0 0 0.0922"/><geometry><cylinder radius="0.06" length="0.1845"/></geometry></collision>
  </link>
  <joint name="j5" type="revolute">
    <parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" effort="110" velocity="2.44"/>
  </joint>
  <link name="l6">
    <inertial><origin xyz="0 0 0.0405"/><mass value="1.8"/><inertia ixx="0.00260" ixy="0" ixz="0" iyy="0.00260" iyz="0" izz="0.00324"/></inertial>
    <collision><origin xyz="0 0 0.0405"/><geometry><cylinder radius="0.06" length="0.0810"/></geometry></collision>
  </link>
  <joint name="j6" type="revolute">
    <parent link="l5"/><child link="l6"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" effort="40" velocity="3.14"/>
  </joint>
  <link name="l7">
    <inertial><origin xyz="0 0 0.0225"/><mass value="0.3"/><inertia ixx="0.00032" ixy="0" ixz="0" iyy="0.00032" iyz="0" izz="0.00054"/></inertial>
    <collision><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.06" length="0.0450"/></geometry></collision>
  </link>
  <joint name="j7" type="revolute">
    <parent link="l6"/><child link="l7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0543" upper="3.0543" effort="40" velocity="3.14"/>
  </joint>
  <link name="tool"/>
  <joint name="flange" type="fixed"><parent link="l7"/><child link="tool"/><origin xyz="0 0 0.045"/></joint>
  <link name="camera_link"/>
  <joint name="camera_mount" type="fixed"><parent link="tool"/><child link="camera_link"/><origin xyz="0 0 0.02" rpy="0 0 0"/></joint>
</robot>
