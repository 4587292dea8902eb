<?xml version="1.0"?>
<!--
  Robotiq 2F-85 parallel gripper, 85 mm stroke. The real finger is a four-bar linkage that keeps
  the pads parallel; here each pad slides on a prismatic joint along the gripper's y axis, which
  gives the same pad positions across the stroke. Joint value 0 is fully open (pads 85 mm apart),
  0.0425 fully closed (pads touching); the right finger mimics the left.
  Frames: z is the approach axis (out of the flange), y the closing axis. tcp lies midway between
  the pads, at the centre of their 40 mm length.
-->
<robot name="robotiq_2f85">
  <material name="robotiq_black"><color rgba="0.10 0.10 0.10 1"/></material>
  <material name="robotiq_grey"><color rgba="0.55 0.55 0.57 1"/></material>
  <material name="pad_rubber"><color rgba="0.25 0.25 0.25 1"/></material>

  <link name="robotiq_85_base_link">
    <visual><origin xyz="0 0 0.005"/><geometry><cylinder radius="0.0375" length="0.01"/></geometry><material name="robotiq_black"/></visual>
    <visual><origin xyz="0 0 0.0525"/><geometry><box size="0.06 0.12 0.075"/></geometry><material name="robotiq_black"/></visual>
    <collision><origin xyz="0 0 0.005"/><geometry><cylinder radius="0.0375" length="0.01"/></geometry></collision>
    <collision><origin xyz="0 0 0.0525"/><geometry><box size="0.06 0.12 0.075"/></geometry></collision>
    <inertial><origin xyz="0 0 0.045"/><mass value="0.636"/><inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0008"/></inertial>
  </link>
  <link name="robotiq_85_left_finger_link">
    <visual><origin xyz="0 0.012 0.105"/><geometry><box size="0.022 0.016 0.03"/></geometry><material name="robotiq_grey"/></visual>
    <visual><origin xyz="0 0.004 0.14"/><geometry><box size="0.022 0.008 0.04"/></geometry><material name="pad_rubber"/></visual>
    <collision><origin xyz="0 0.012 0.105"/><geometry><box size="0.022 0.016 0.03"/></geometry></collision>
    <collision><origin xyz="0 0.004 0.14"/><geometry><box size="0.022 0.008 0.04"/></geometry></collision>
    <inertial><origin xyz="0 0.008 0.12"/><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial>
  </link>
  <link name="robotiq_85_right_finger_link">
    <visual><origin xyz="0 -0.012 0.105"/><geometry><box size="0.022 0.016 0.03"/></geometry><material name="robotiq_grey"/></visual>
    <visual><origin xyz="0 -0.004 0.14"/><geometry><box size="0.022 0.008 0.04"/></geometry><material name="pad_rubber"/></visual>
    <collision><origin xyz="0 -0.012 0.105"/><geometry><box size="0.022 0.016 0.03"/></geometry></collision>
    <collision><origin xyz="0 -0.004 0.14"/><geometry><box size="0.022 0.008 0.04"/></geometry></collision>
    <inertial><origin xyz="0 -0.008 0.12"/><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/></inertial>
  </link>
  <link name="tcp"/>

  <joint name="robotiq_85_left_finger_joint" type="prismatic">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_left_finger_link"/>
    <origin xyz="0 0.0425 0" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.0425" effort="235" velocity="0.15"/>
  </joint>
  <joint name="robotiq_85_right_finger_joint" type="prismatic">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_right_finger_link"/>
    <origin xyz="0 -0.0425 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0425" effort="235" velocity="0.15"/>
    <mimic joint="robotiq_85_left_finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="tcp_fixed_joint" type="fixed">
    <parent link="robotiq_85_base_link"/><child link="tcp"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
  </joint>
</robot>
