<?xml version="1.0"?>
<!-- synth module B (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="B" kind="base" price="2500" in="in" out="out">
  <description>Fixed base: a 0.2 m column along z; its in frame is the robot's root.</description>
  <link name="${prefix}in">
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="synth_grey"><color rgba="0.5 0.5 0.5 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0233333" ixy="0" ixz="0" iyy="0.0233333" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}in"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
