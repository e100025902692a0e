<?xml version="1.0"?>
<!-- synth module L3 (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="L3" kind="link" price="500" in="in" out="out">
  <description>Link, 0.75 m along z, then the out frame twists 90 deg about x (alpha = 90 deg).</description>
  <link name="${prefix}in">
    <visual>
      <origin xyz="0 0 0.375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.75"/></geometry>
      <material name="synth_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.75"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.375" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.148125" ixy="0" ixz="0" iyy="0.148125" iyz="0" izz="0.015"/>
    </inertial>
  </link>
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}in"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.75" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
