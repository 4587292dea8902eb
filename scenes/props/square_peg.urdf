<?xml version="1.0"?>
<!--
  One square peg for insert_onto_square_peg (rlbench18.md 2.16): 0.025 x 0.025 x 0.12 m, its
  origin at the centre of its lower face. The task stands three of them on the base bar, 2 cm
  up, so their tops are 0.14 m above the table. The square ring's hole is 0.03 m: 2.5 mm of
  clearance on each side. The colour is set by the task. Static.
-->
<robot name="square_peg">
  <material name="wood"><color rgba="0.6 0.45 0.3 1"/></material>
  <link name="peg">
    <visual><origin xyz="0 0 0.06"/><geometry><box size="0.025 0.025 0.12"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 0 0.06"/><geometry><box size="0.025 0.025 0.12"/></geometry></collision>
  </link>
</robot>
