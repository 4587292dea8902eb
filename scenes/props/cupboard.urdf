<?xml version="1.0"?>
<!--
  The cupboard of put_groceries_in_cupboard (rlbench18.md 2.13; RLBench's model is not
  retrievable, so every dimension here is estimated). Its origin lies on the table at the middle
  of the open front's lower edge, x pointing into the cupboard, z up. Static.

  0.30 m deep, 0.40 m wide, 0.50 m tall, boards 15 mm thick, no doors. The bottom shelf is a
  20 mm floor board; the bottom compartment above it is 0.25 m tall (to the middle shelf's
  underside at 0.27 m), 0.37 m wide and 0.285 m deep inside; the upper one is 0.20 m tall.
  The spec's estimates (shelves at 0.3 and 0.5 m, 0.65 m tall) are RLBench's scale for the
  Panda, whose home pose holds the gripper about 0.72 m above the table. The UR5's home pose
  holds the pads' lower ends 0.528 m above it, so a cupboard taller than that would stand in
  the arm wherever it is placed under it. The height is kept below that, and the bottom
  compartment kept tall enough for the tallest grocery standing (the crackers, 0.21 m) with
  3 cm to spare.
-->
<robot name="cupboard">
  <material name="white"><color rgba="0.92 0.91 0.88 1"/></material>
  <material name="shelf"><color rgba="0.82 0.80 0.76 1"/></material>
  <link name="cupboard">
    <!-- floor board: the bottom shelf -->
    <visual><origin xyz="0.15 0 0.01"/><geometry><box size="0.30 0.40 0.02"/></geometry><material name="shelf"/></visual>
    <collision><origin xyz="0.15 0 0.01"/><geometry><box size="0.30 0.40 0.02"/></geometry></collision>
    <!-- back panel -->
    <visual><origin xyz="0.2925 0 0.26"/><geometry><box size="0.015 0.40 0.48"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.2925 0 0.26"/><geometry><box size="0.015 0.40 0.48"/></geometry></collision>
    <!-- sides -->
    <visual><origin xyz="0.1425 0.1925 0.26"/><geometry><box size="0.285 0.015 0.48"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.1425 0.1925 0.26"/><geometry><box size="0.285 0.015 0.48"/></geometry></collision>
    <visual><origin xyz="0.1425 -0.1925 0.26"/><geometry><box size="0.285 0.015 0.48"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.1425 -0.1925 0.26"/><geometry><box size="0.285 0.015 0.48"/></geometry></collision>
    <!-- middle shelf -->
    <visual><origin xyz="0.1425 0 0.2775"/><geometry><box size="0.285 0.37 0.015"/></geometry><material name="shelf"/></visual>
    <collision><origin xyz="0.1425 0 0.2775"/><geometry><box size="0.285 0.37 0.015"/></geometry></collision>
    <!-- top board -->
    <visual><origin xyz="0.15 0 0.4925"/><geometry><box size="0.30 0.40 0.015"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.15 0 0.4925"/><geometry><box size="0.30 0.40 0.015"/></geometry></collision>
  </link>
</robot>
