<?xml version="1.0"?>
<!--
  The base bar the three square pegs stand on, for insert_onto_square_peg (rlbench18.md 2.16):
  0.40 x 0.10 x 0.02 m, its origin on the table under its centre. Static.
-->
<robot name="peg_base">
  <material name="wood"><color rgba="0.55 0.42 0.3 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.01"/><geometry><box size="0.40 0.10 0.02"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><box size="0.40 0.10 0.02"/></geometry></collision>
  </link>
</robot>
