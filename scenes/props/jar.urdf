<?xml version="1.0"?>
<!--
  Jar for close_jar (rlbench18.md 2.7): a static jar, diameter 0.091 m, rim 0.106 m above the
  table. It collides as a solid cylinder, which is all a lid resting on its rim needs (the task
  has no thread physics). The colour is set by the task.
-->
<robot name="jar">
  <material name="glass"><color rgba="0.8 0.8 0.85 1"/></material>
  <link name="jar">
    <visual><origin xyz="0 0 0.053"/><geometry><cylinder radius="0.0455" length="0.106"/></geometry><material name="glass"/></visual>
    <collision><origin xyz="0 0 0.053"/><geometry><cylinder radius="0.0455" length="0.106"/></geometry></collision>
    <inertial><mass value="0.3"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0003"/></inertial>
  </link>
</robot>
