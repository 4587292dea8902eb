<?xml version="1.0"?>
<!--
  The cupboard of put_groceries_in_cupboard (rlbench18.md 2.13; RLBench's model is not
  retrievable, so every dimension here is estimated). Its origin lies on the table at the middle
  of the open front's lower edge, x pointing into the cupboard, z up. Static.

  0.30 m deep, 0.46 m wide, 0.715 m tall, boards 15 mm thick, no doors. A solid plinth carries
  the bottom shelf, whose upper face is 0.22 m above the table; the bottom compartment is 0.30 m
  tall (to the middle shelf's underside at 0.52 m) and its inside 0.43 m wide and 0.285 m deep.
  The spec's estimates (shelves at 0.3 and 0.5 m, 0.65 m tall) leave 0.2 m between the shelves,
  less than the crackers box's 0.21 m standing: the bottom compartment is made tall enough for
  the tallest grocery standing plus the gripper's height above its grasp, and the plinth lower,
  keeping the total height near the spec's. The plinth also keeps groceries from lying under
  the cupboard.
-->
<robot name="cupboard">
  <material name="white"><color rgba="0.92 0.91 0.88 1"/></material>
  <material name="shelf"><color rgba="0.82 0.80 0.76 1"/></material>
  <link name="cupboard">
    <!-- plinth; its top is the bottom shelf -->
    <visual><origin xyz="0.15 0 0.11"/><geometry><box size="0.30 0.46 0.22"/></geometry><material name="shelf"/></visual>
    <collision><origin xyz="0.15 0 0.11"/><geometry><box size="0.30 0.46 0.22"/></geometry></collision>
    <!-- back panel -->
    <visual><origin xyz="0.2925 0 0.4675"/><geometry><box size="0.015 0.46 0.495"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.2925 0 0.4675"/><geometry><box size="0.015 0.46 0.495"/></geometry></collision>
    <!-- sides -->
    <visual><origin xyz="0.1425 0.2225 0.4675"/><geometry><box size="0.285 0.015 0.495"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.1425 0.2225 0.4675"/><geometry><box size="0.285 0.015 0.495"/></geometry></collision>
    <visual><origin xyz="0.1425 -0.2225 0.4675"/><geometry><box size="0.285 0.015 0.495"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.1425 -0.2225 0.4675"/><geometry><box size="0.285 0.015 0.495"/></geometry></collision>
    <!-- middle shelf -->
    <visual><origin xyz="0.1425 0 0.5275"/><geometry><box size="0.285 0.43 0.015"/></geometry><material name="shelf"/></visual>
    <collision><origin xyz="0.1425 0 0.5275"/><geometry><box size="0.285 0.43 0.015"/></geometry></collision>
    <!-- top board -->
    <visual><origin xyz="0.15 0 0.7075"/><geometry><box size="0.30 0.46 0.015"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.15 0 0.7075"/><geometry><box size="0.30 0.46 0.015"/></geometry></collision>
  </link>
</robot>
