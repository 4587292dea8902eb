<?xml version="1.0"?>
<!--
  UR5 arm. Link frames and joint names follow the ur_description package, so forward
  kinematics from base_link to tool0 agrees with the official URDF and with the UR5's standard
  DH model (base_link is the DH base frame turned by pi about z, as in ur_description).
  Kinematics: d1 0.089159, a2 0.425, a3 0.39225, d4 0.10915, d5 0.09465, d6 0.0823 (m).
  Collision and visual geometry are primitives that envelope the real links.
-->
<robot name="ur5">
  <material name="ur_grey"><color rgba="0.62 0.64 0.67 1"/></material>
  <material name="ur_blue"><color rgba="0.33 0.55 0.75 1"/></material>
  <material name="ur_dark"><color rgba="0.20 0.20 0.22 1"/></material>

  <link name="base_link">
    <visual><origin xyz="0 0 0.043"/><geometry><cylinder radius="0.075" length="0.086"/></geometry><material name="ur_dark"/></visual>
    <collision><origin xyz="0 0 0.043"/><geometry><cylinder radius="0.075" length="0.086"/></geometry></collision>
    <inertial><mass value="4.0"/><inertia ixx="0.00443" ixy="0" ixz="0" iyy="0.00443" iyz="0" izz="0.0072"/></inertial>
  </link>
  <link name="shoulder_link">
    <visual><origin xyz="0 0 0"/><geometry><cylinder radius="0.06" length="0.135"/></geometry><material name="ur_blue"/></visual>
    <visual><origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059" length="0.13"/></geometry><material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.06" length="0.135"/></geometry></collision>
    <collision><origin xyz="0 0.07 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059" length="0.13"/></geometry></collision>
    <inertial><mass value="3.7"/><inertia ixx="0.0103" ixy="0" ixz="0" iyy="0.0103" iyz="0" izz="0.0067"/></inertial>
  </link>
  <link name="upper_arm_link">
    <visual><origin xyz="0 0 0.2125"/><geometry><cylinder radius="0.054" length="0.425"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0.425"/><geometry><sphere radius="0.054"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.054"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 -0.06 0.425" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.12"/></geometry><material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0.2125"/><geometry><cylinder radius="0.054" length="0.425"/></geometry></collision>
    <collision><origin xyz="0 0 0.425"/><geometry><sphere radius="0.054"/></geometry></collision>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.054"/></geometry></collision>
    <collision><origin xyz="0 -0.06 0.425" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.12"/></geometry></collision>
    <inertial><origin xyz="0 0 0.28"/><mass value="8.393"/><inertia ixx="0.2269" ixy="0" ixz="0" iyy="0.2269" iyz="0" izz="0.0151"/></inertial>
  </link>
  <link name="forearm_link">
    <visual><origin xyz="0 0 0.196125"/><geometry><cylinder radius="0.043" length="0.39225"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0.39225"/><geometry><sphere radius="0.043"/></geometry><material name="ur_grey"/></visual>
    <visual><origin xyz="0 0 0"/><geometry><sphere radius="0.043"/></geometry><material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0.196125"/><geometry><cylinder radius="0.043" length="0.39225"/></geometry></collision>
    <collision><origin xyz="0 0 0.39225"/><geometry><sphere radius="0.043"/></geometry></collision>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.043"/></geometry></collision>
    <inertial><origin xyz="0 0 0.25"/><mass value="2.275"/><inertia ixx="0.0494" ixy="0" ixz="0" iyy="0.0494" iyz="0" izz="0.004095"/></inertial>
  </link>
  <link name="wrist_1_link">
    <visual><origin xyz="0 0.047 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.094"/></geometry><material name="ur_blue"/></visual>
    <collision><origin xyz="0 0.047 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.045" length="0.094"/></geometry></collision>
    <inertial><mass value="1.219"/><inertia ixx="0.00255" ixy="0" ixz="0" iyy="0.00255" iyz="0" izz="0.0021942"/></inertial>
  </link>
  <link name="wrist_2_link">
    <visual><origin xyz="0 0 0.024"/><geometry><cylinder radius="0.045" length="0.094"/></geometry><material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0.024"/><geometry><cylinder radius="0.045" length="0.094"/></geometry></collision>
    <inertial><mass value="1.219"/><inertia ixx="0.00255" ixy="0" ixz="0" iyy="0.00255" iyz="0" izz="0.0021942"/></inertial>
  </link>
  <link name="wrist_3_link">
    <visual><origin xyz="0 0.0561 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.0375" length="0.0524"/></geometry><material name="ur_dark"/></visual>
    <collision><origin xyz="0 0.0561 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.0375" length="0.0524"/></geometry></collision>
    <inertial><mass value="0.1879"/><inertia ixx="0.000171" ixy="0" ixz="0" iyy="0.000171" iyz="0" izz="0.000132"/></inertial>
  </link>
  <link name="ee_link"/>
  <link name="base"/>
  <link name="tool0"/>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/><child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 -3.141592653589793"/>
  </joint>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/>
    <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
</robot>
