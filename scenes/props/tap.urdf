<?xml version="1.0"?>
<!--
  Tap for turn_tap (rlbench18.md 2.5; RLBench's model is a mesh that could not be read, so the
  geometry is estimated). Frame: origin on the table under the tap's centre, spout along +x.
  A 0.10 x 0.36 x 0.04 m plinth carries a spout (a 0.20 m column with an arm along +x) and two
  handles 0.24 m apart (y = +-0.12; the spec gives 0.15 to 0.25 m), each on a post and a
  revolute joint with a vertical axis at 0.11 m; a handle is a lever 0.11 m long, 22 mm wide and
  20 mm high, its top 0.15 m above the table (the spec gives 0.13 to 0.15 m), on a 20 mm hub
  narrower than the lever, so the 2F-85's pads can close across the lever from above.
  RLBench's success is the joint turned by more than 1.57 rad; the joints turn +-3.1 rad, with
  light damping and 0.02 N m of friction so a handle stays where it is left.
-->
<robot name="tap">
  <material name="chrome"><color rgba="0.75 0.76 0.78 1"/></material>
  <material name="plinth"><color rgba="0.30 0.30 0.32 1"/></material>
  <material name="left_handle"><color rgba="0.20 0.35 0.80 1"/></material>
  <material name="right_handle"><color rgba="0.80 0.20 0.20 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.10 0.36 0.04"/></geometry><material name="plinth"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.10 0.36 0.04"/></geometry></collision>
    <visual><origin xyz="-0.02 0 0.14"/><geometry><cylinder radius="0.02" length="0.20"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="-0.02 0 0.14"/><geometry><cylinder radius="0.02" length="0.20"/></geometry></collision>
    <visual><origin xyz="0.03 0 0.225"/><geometry><box size="0.12 0.03 0.03"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="0.03 0 0.225"/><geometry><box size="0.12 0.03 0.03"/></geometry></collision>
    <visual><origin xyz="0 0.12 0.075"/><geometry><cylinder radius="0.01" length="0.07"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="0 0.12 0.075"/><geometry><cylinder radius="0.01" length="0.07"/></geometry></collision>
    <visual><origin xyz="0 -0.12 0.075"/><geometry><cylinder radius="0.01" length="0.07"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="0 -0.12 0.075"/><geometry><cylinder radius="0.01" length="0.07"/></geometry></collision>
    <inertial><mass value="3.0"/><inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/></inertial>
  </link>
  <link name="left_handle">
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.01" length="0.02"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.01" length="0.02"/></geometry></collision>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.11 0.022 0.02"/></geometry><material name="left_handle"/></visual>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.11 0.022 0.02"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00005"/></inertial>
  </link>
  <joint name="left_joint" type="revolute">
    <parent link="base"/><child link="left_handle"/>
    <origin xyz="0 0.12 0.11"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="10" velocity="3"/>
    <dynamics damping="0.01" friction="0.02"/>
  </joint>
  <link name="right_handle">
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.01" length="0.02"/></geometry><material name="chrome"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.01" length="0.02"/></geometry></collision>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.11 0.022 0.02"/></geometry><material name="right_handle"/></visual>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.11 0.022 0.02"/></geometry></collision>
    <inertial><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00005"/></inertial>
  </link>
  <joint name="right_joint" type="revolute">
    <parent link="base"/><child link="right_handle"/>
    <origin xyz="0 -0.12 0.11"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="10" velocity="3"/>
    <dynamics damping="0.01" friction="0.02"/>
  </joint>
</robot>
