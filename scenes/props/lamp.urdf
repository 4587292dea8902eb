<?xml version="1.0"?>
<!--
  Lamp for light_bulb_in (rlbench18.md 2.10), its origin on the table under the base's centre.
  Base 0.094 x 0.094 x 0.273 m. On it the socket: a tube 0.060 m tall (z 0.273 to 0.333) with
  an outer radius of 0.0255 m (the spec's 0.051 m diameter), built from 12 staves so that it is
  hollow (a single cylinder, or a convex hull, would close it). Its inner faces lie 0.0185 m
  from the axis [est]: the bulb's neck (radius 0.0165 m) enters with 2 mm of play, and the
  glass sphere (radius 0.034 m) comes to rest on the staves' inner edges with the neck's end
  16 mm above the socket's floor, inside RLBench's success box (z 0.279 to 0.314). Static.
-->
<robot name="lamp">
  <material name="black"><color rgba="0.12 0.12 0.13 1"/></material>
  <material name="brass"><color rgba="0.72 0.6 0.3 1"/></material>
  <link name="lamp">
    <visual><origin xyz="0 0 0.1365"/><geometry><box size="0.094 0.094 0.273"/></geometry><material name="black"/></visual>
    <collision><origin xyz="0 0 0.1365"/><geometry><box size="0.094 0.094 0.273"/></geometry></collision>
    <visual><origin xyz="0.02200 0.00000 0.303" rpy="0 0 0.00000"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.02200 0.00000 0.303" rpy="0 0 0.00000"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="0.01905 0.01100 0.303" rpy="0 0 0.52360"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.01905 0.01100 0.303" rpy="0 0 0.52360"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="0.01100 0.01905 0.303" rpy="0 0 1.04720"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.01100 0.01905 0.303" rpy="0 0 1.04720"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="0.00000 0.02200 0.303" rpy="0 0 1.57080"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.00000 0.02200 0.303" rpy="0 0 1.57080"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.01100 0.01905 0.303" rpy="0 0 2.09440"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.01100 0.01905 0.303" rpy="0 0 2.09440"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.01905 0.01100 0.303" rpy="0 0 2.61799"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.01905 0.01100 0.303" rpy="0 0 2.61799"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.02200 0.00000 0.303" rpy="0 0 3.14159"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.02200 0.00000 0.303" rpy="0 0 3.14159"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.01905 -0.01100 0.303" rpy="0 0 3.66519"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.01905 -0.01100 0.303" rpy="0 0 3.66519"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.01100 -0.01905 0.303" rpy="0 0 4.18879"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.01100 -0.01905 0.303" rpy="0 0 4.18879"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="-0.00000 -0.02200 0.303" rpy="0 0 4.71239"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="-0.00000 -0.02200 0.303" rpy="0 0 4.71239"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="0.01100 -0.01905 0.303" rpy="0 0 5.23599"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.01100 -0.01905 0.303" rpy="0 0 5.23599"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
    <visual><origin xyz="0.01905 -0.01100 0.303" rpy="0 0 5.75959"/><geometry><box size="0.0070 0.01367 0.060"/></geometry><material name="brass"/></visual>
    <collision><origin xyz="0.01905 -0.01100 0.303" rpy="0 0 5.75959"/><geometry><box size="0.0070 0.01367 0.060"/></geometry></collision>
  </link>
</robot>
