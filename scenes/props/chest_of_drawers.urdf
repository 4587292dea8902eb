<?xml version="1.0"?>
<!--
  Chest of drawers for open_drawer and put_item_in_drawer (rlbench18.md 2.1). Frame: origin on
  the table under the chest's centre, drawers sliding out along +y. Carcass 0.38 m cube on four
  0.093 m legs; three drawers 0.37 x 0.38 x 0.118 m at z 0.100-0.218, 0.220-0.338, 0.340-0.458
  (their fronts 0.112 m tall, 8 mm apart: fronts 2 mm apart caught on each other as a pulled
  drawer pitched in its joint, and dragged the drawer above along),
  each on a prismatic joint 0 to 0.30 m.
  Estimates (the RLBench model is a mesh): the bar handles stand 25 mm proud of the drawer fronts
  on two posts (RLBench's sit at 6 mm, which the longer 2F-85 pads cannot reach around), the
  drawers slide with light viscous damping and 0.3 N of friction so they stay where they are
  left, and the drawer masses are RLBench's 0.338 kg.
-->
<robot name="chest_of_drawers">
  <material name="wood"><color rgba="0.55 0.38 0.22 1"/></material>
  <material name="drawer_wood"><color rgba="0.72 0.55 0.36 1"/></material>
  <material name="metal"><color rgba="0.25 0.25 0.28 1"/></material>
  <link name="carcass">
    <visual><origin xyz="-0.175 -0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="-0.175 -0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry></collision>
    <visual><origin xyz="-0.175 0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="-0.175 0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry></collision>
    <visual><origin xyz="0.175 -0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0.175 -0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry></collision>
    <visual><origin xyz="0.175 0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0.175 0.175 0.0465"/><geometry><box size="0.03 0.03 0.093"/></geometry></collision>
    <visual><origin xyz="0 0 0.0965"/><geometry><box size="0.38 0.38 0.007"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 0 0.0965"/><geometry><box size="0.38 0.38 0.007"/></geometry></collision>
    <visual><origin xyz="-0.19 0 0.2795"/><geometry><box size="0.01 0.38 0.373"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="-0.19 0 0.2795"/><geometry><box size="0.01 0.38 0.373"/></geometry></collision>
    <visual><origin xyz="0.19 0 0.2795"/><geometry><box size="0.01 0.38 0.373"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0.19 0 0.2795"/><geometry><box size="0.01 0.38 0.373"/></geometry></collision>
    <visual><origin xyz="0 -0.195 0.2795"/><geometry><box size="0.38 0.01 0.373"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 -0.195 0.2795"/><geometry><box size="0.38 0.01 0.373"/></geometry></collision>
    <visual><origin xyz="0 0 0.462"/><geometry><box size="0.39 0.39 0.008"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 0 0.462"/><geometry><box size="0.39 0.39 0.008"/></geometry></collision>
    <inertial><mass value="5.3"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <link name="drawer_bottom">
    <visual><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry></collision>
    <visual><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry></collision>
    <visual><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry></collision>
    <visual><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry></collision>
    <inertial><mass value="0.338"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.007"/></inertial>
  </link>
  <joint name="drawer_bottom_joint" type="prismatic">
    <parent link="carcass"/><child link="drawer_bottom"/>
    <origin xyz="0 0 0.159"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.30" effort="100" velocity="1"/>
    <dynamics damping="2.0" friction="0.3"/>
  </joint>
  <link name="drawer_middle">
    <visual><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry></collision>
    <visual><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry></collision>
    <visual><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry></collision>
    <visual><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry></collision>
    <inertial><mass value="0.338"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.007"/></inertial>
  </link>
  <joint name="drawer_middle_joint" type="prismatic">
    <parent link="carcass"/><child link="drawer_middle"/>
    <origin xyz="0 0 0.279"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.30" effort="100" velocity="1"/>
    <dynamics damping="2.0" friction="0.3"/>
  </joint>
  <link name="drawer_top">
    <visual><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0.184 0"/><geometry><box size="0.37 0.012 0.112"/></geometry></collision>
    <visual><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><box size="0.35 0.36 0.008"/></geometry></collision>
    <visual><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="-0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0.177 0 -0.005"/><geometry><box size="0.008 0.36 0.1"/></geometry></collision>
    <visual><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry><material name="drawer_wood"/></visual>
    <collision><origin xyz="0 -0.184 -0.005"/><geometry><box size="0.35 0.008 0.1"/></geometry></collision>
    <visual><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="-0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0.033 0.2025 0"/><geometry><box size="0.008 0.025 0.012"/></geometry></collision>
    <visual><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry><material name="metal"/></visual>
    <collision><origin xyz="0 0.215 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.0075" length="0.075"/></geometry></collision>
    <inertial><mass value="0.338"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.007"/></inertial>
  </link>
  <joint name="drawer_top_joint" type="prismatic">
    <parent link="carcass"/><child link="drawer_top"/>
    <origin xyz="0 0 0.399"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.30" effort="100" velocity="1"/>
    <dynamics damping="2.0" friction="0.3"/>
  </joint>
</robot>
