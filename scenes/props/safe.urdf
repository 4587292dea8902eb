<?xml version="1.0"?>
<!--
  Safe for put_money_in_safe (rlbench18.md 2.11; RLBench's model is a mesh, so the body is
  rebuilt from boxes to the spec's figures). Frame: origin on the table under the safe's centre,
  the opening facing +y. Outer body 0.31 (x) x 0.24 (y) x 0.494 m: a 19 mm floor plate, 20 mm
  walls and roof, no front. Two 10 mm shelves divide the inside into three compartments 0.27 m
  wide and 0.22 m deep, their floors at 0.019, 0.164 and 0.319 m above the table (the spec's
  placement heights, 0.041, 0.186 and 0.341 m, less the money's half thickness and the 6 mm by
  which the tool centre sits above its centre). The door is fixed open, as in RLBench (its hinge
  joint is never driven): a 0.29 m panel hinged at the front +x corner and folded back flat
  against the front plane, reaching 0.29 m past the safe's +x side (the spec's door spans
  0.28 m from its hinge). Static.
-->
<robot name="safe">
  <material name="steel"><color rgba="0.34 0.36 0.38 1"/></material>
  <material name="inside"><color rgba="0.55 0.56 0.55 1"/></material>
  <link name="safe">
    <visual><origin xyz="0 0 0.0095"/><geometry><box size="0.31 0.24 0.019"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0.0095"/><geometry><box size="0.31 0.24 0.019"/></geometry></collision>
    <visual><origin xyz="0 0 0.484"/><geometry><box size="0.31 0.24 0.02"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 0 0.484"/><geometry><box size="0.31 0.24 0.02"/></geometry></collision>
    <visual><origin xyz="-0.145 0 0.2465"/><geometry><box size="0.02 0.24 0.455"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="-0.145 0 0.2465"/><geometry><box size="0.02 0.24 0.455"/></geometry></collision>
    <visual><origin xyz="0.145 0 0.2465"/><geometry><box size="0.02 0.24 0.455"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0.145 0 0.2465"/><geometry><box size="0.02 0.24 0.455"/></geometry></collision>
    <visual><origin xyz="0 -0.11 0.2465"/><geometry><box size="0.27 0.02 0.455"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0 -0.11 0.2465"/><geometry><box size="0.27 0.02 0.455"/></geometry></collision>
    <visual><origin xyz="0 0.01 0.159"/><geometry><box size="0.27 0.22 0.01"/></geometry><material name="inside"/></visual>
    <collision><origin xyz="0 0.01 0.159"/><geometry><box size="0.27 0.22 0.01"/></geometry></collision>
    <visual><origin xyz="0 0.01 0.314"/><geometry><box size="0.27 0.22 0.01"/></geometry><material name="inside"/></visual>
    <collision><origin xyz="0 0.01 0.314"/><geometry><box size="0.27 0.22 0.01"/></geometry></collision>
    <visual><origin xyz="0.30 0.13 0.2465"/><geometry><box size="0.29 0.02 0.455"/></geometry><material name="steel"/></visual>
    <collision><origin xyz="0.30 0.13 0.2465"/><geometry><box size="0.29 0.02 0.455"/></geometry></collision>
    <inertial><mass value="7.0"/><inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.1"/></inertial>
  </link>
</robot>
