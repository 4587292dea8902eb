<?xml version="1.0"?>
<!--
  Bulb holder for light_bulb_in (rlbench18.md 2.10), its origin on the table under its centre:
  a disc 0.099 m across and 0.018 m thick on which the bulb's neck stands, and four prongs
  around the neck (inner faces 0.018 m from the axis, 1.5 mm from the neck) from the disc's top
  to 0.055 m, which keep the top-heavy bulb upright. The spec's holder is 0.074 m tall; the
  prongs stop below the glass here [est] (the sphere's underside is 0.061 m up at the prongs'
  radius), so that they never touch it. The colour is set by the task. Static.
-->
<robot name="bulb_holder">
  <material name="holder"><color rgba="0.6 0.6 0.6 1"/></material>
  <link name="holder">
    <visual><origin xyz="0 0 0.009"/><geometry><cylinder radius="0.0495" length="0.018"/></geometry><material name="holder"/></visual>
    <collision><origin xyz="0 0 0.009"/><geometry><cylinder radius="0.0495" length="0.018"/></geometry></collision>
    <visual><origin xyz="0.0210 0.0000 0.0365" rpy="0 0 0.00000"/><geometry><box size="0.006 0.010 0.037"/></geometry><material name="holder"/></visual>
    <collision><origin xyz="0.0210 0.0000 0.0365" rpy="0 0 0.00000"/><geometry><box size="0.006 0.010 0.037"/></geometry></collision>
    <visual><origin xyz="0.0000 0.0210 0.0365" rpy="0 0 1.57080"/><geometry><box size="0.006 0.010 0.037"/></geometry><material name="holder"/></visual>
    <collision><origin xyz="0.0000 0.0210 0.0365" rpy="0 0 1.57080"/><geometry><box size="0.006 0.010 0.037"/></geometry></collision>
    <visual><origin xyz="-0.0210 0.0000 0.0365" rpy="0 0 3.14159"/><geometry><box size="0.006 0.010 0.037"/></geometry><material name="holder"/></visual>
    <collision><origin xyz="-0.0210 0.0000 0.0365" rpy="0 0 3.14159"/><geometry><box size="0.006 0.010 0.037"/></geometry></collision>
    <visual><origin xyz="-0.0000 -0.0210 0.0365" rpy="0 0 4.71239"/><geometry><box size="0.006 0.010 0.037"/></geometry><material name="holder"/></visual>
    <collision><origin xyz="-0.0000 -0.0210 0.0365" rpy="0 0 4.71239"/><geometry><box size="0.006 0.010 0.037"/></geometry></collision>
  </link>
</robot>
