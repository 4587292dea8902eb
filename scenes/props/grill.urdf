<?xml version="1.0"?>
<!--
  Grill for meat_off_grill (rlbench18.md 2.4; RLBench's model could not be read, so the geometry
  is estimated from close_grill's collision box, 0.299 x 0.553 x 0.298 m). Frame: origin on the
  table under the grill's centre. A 0.30 x 0.55 x 0.285 m body; on it a grate of ten 8 mm bars
  along y, 30 mm apart, their tops 0.30 m above the table (the spec's grate height), inside a
  rim 2 cm higher than the grate. The lid of RLBench's grill is not part of this task and is
  left out. Static.
-->
<robot name="grill">
  <material name="body"><color rgba="0.12 0.12 0.13 1"/></material>
  <material name="grate"><color rgba="0.45 0.45 0.47 1"/></material>
  <link name="grill">
    <visual><origin xyz="0 0 0.1425"/><geometry><box size="0.30 0.55 0.285"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0.1425"/><geometry><box size="0.30 0.55 0.285"/></geometry></collision>
    <visual><origin xyz="-0.135 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="-0.135 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="-0.105 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="-0.105 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="-0.075 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="-0.075 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="-0.045 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="-0.045 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="-0.015 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="-0.015 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.015 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="0.015 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.045 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="0.045 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.075 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="0.075 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.105 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="0.105 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.135 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry><material name="grate"/></visual>
    <collision><origin xyz="0.135 0 0.2925"/><geometry><box size="0.008 0.53 0.015"/></geometry></collision>
    <visual><origin xyz="0.145 0 0.3025"/><geometry><box size="0.01 0.55 0.035"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.145 0 0.3025"/><geometry><box size="0.01 0.55 0.035"/></geometry></collision>
    <visual><origin xyz="-0.145 0 0.3025"/><geometry><box size="0.01 0.55 0.035"/></geometry><material name="body"/></visual>
    <collision><origin xyz="-0.145 0 0.3025"/><geometry><box size="0.01 0.55 0.035"/></geometry></collision>
    <visual><origin xyz="0 0.27 0.3025"/><geometry><box size="0.30 0.01 0.035"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0.27 0.3025"/><geometry><box size="0.30 0.01 0.035"/></geometry></collision>
    <visual><origin xyz="0 -0.27 0.3025"/><geometry><box size="0.30 0.01 0.035"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 -0.27 0.3025"/><geometry><box size="0.30 0.01 0.035"/></geometry></collision>
    <inertial><mass value="8.0"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial>
  </link>
</robot>
