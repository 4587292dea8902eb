<?xml version="1.0"?>
<!--
  Push button for push_buttons (rlbench18.md 2.15): a 0.10 x 0.10 x 0.021 m base with a
  cylindrical cap (diameter 0.056 m) on a prismatic joint along +z. Joint range -0.007 to
  +0.003 m, rest +0.003 (cap top 0.029 m above the table); the spring (K 250 N/m, damping
  6.25 N s/m, RLBench's drive) returns it when released. The cap's mass (5 g) is an estimate
  small enough that gravity sags the spring by only 0.2 mm.
-->
<robot name="push_button">
  <material name="button_base"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="button_cap"><color rgba="0.5 0 0 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.0105"/><geometry><box size="0.10 0.10 0.021"/></geometry><material name="button_base"/></visual>
    <collision><origin xyz="0 0 0.0105"/><geometry><box size="0.10 0.10 0.021"/></geometry></collision>
    <inertial><mass value="0.5"/><inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0008"/></inertial>
  </link>
  <link name="cap">
    <visual><geometry><cylinder radius="0.028" length="0.008"/></geometry><material name="button_cap"/></visual>
    <collision><geometry><cylinder radius="0.028" length="0.008"/></geometry></collision>
    <inertial><mass value="0.005"/><inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000002"/></inertial>
  </link>
  <joint name="cap_joint" type="prismatic">
    <parent link="base"/><child link="cap"/>
    <origin xyz="0 0 0.022"/><axis xyz="0 0 1"/>
    <limit lower="-0.007" upper="0.003" effort="250" velocity="1"/>
    <dynamics damping="6.25"/>
    <spring stiffness="250" rest="0.003"/>
  </joint>
</robot>
