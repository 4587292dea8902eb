<?xml version="1.0"?>
<!--
  Wine rack for place_wine_at_rack_location (rlbench18.md 2.12), in the task frame: two cross
  bars along x at y 0.185 and 0.365 with a 44 mm notch at each slot (x -0.065 right, 0.051
  middle, 0.170 left). A 60 mm bottle lying along y rests on the notch edges with its axis at
  z 0.113, the height of RLBench's slot axes. The notch shape is an estimate (the RLBench model
  is a mesh); the bar tops (z 0.0926) are chosen to give that axis height.
-->
<robot name="wine_rack">
  <material name="rack_wood"><color rgba="0.45 0.3 0.18 1"/></material>
  <link name="rack">
    <visual><origin xyz="-0.1010 0.185 0.0463"/><geometry><box size="0.0280 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="-0.1010 0.185 0.0463"/><geometry><box size="0.0280 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="-0.0070 0.185 0.0463"/><geometry><box size="0.0720 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="-0.0070 0.185 0.0463"/><geometry><box size="0.0720 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="0.1105 0.185 0.0463"/><geometry><box size="0.0750 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="0.1105 0.185 0.0463"/><geometry><box size="0.0750 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="0.2035 0.185 0.0463"/><geometry><box size="0.0230 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="0.2035 0.185 0.0463"/><geometry><box size="0.0230 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="-0.1010 0.365 0.0463"/><geometry><box size="0.0280 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="-0.1010 0.365 0.0463"/><geometry><box size="0.0280 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="-0.0070 0.365 0.0463"/><geometry><box size="0.0720 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="-0.0070 0.365 0.0463"/><geometry><box size="0.0720 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="0.1105 0.365 0.0463"/><geometry><box size="0.0750 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="0.1105 0.365 0.0463"/><geometry><box size="0.0750 0.02 0.0926"/></geometry></collision>
    <visual><origin xyz="0.2035 0.365 0.0463"/><geometry><box size="0.0230 0.02 0.0926"/></geometry><material name="rack_wood"/></visual>
    <collision><origin xyz="0.2035 0.365 0.0463"/><geometry><box size="0.0230 0.02 0.0926"/></geometry></collision>
    <inertial><mass value="2.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
</robot>
