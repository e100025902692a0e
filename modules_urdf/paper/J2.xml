<?xml version="1.0"?>
<!-- synth module J2 (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="J2" kind="joint" price="2600" in="in" out="out">
  <description>Prismatic joint, 0.25 m housing: slides the out frame along z by q; 75 N, [0, 0.2] m.</description>
  <link name="${prefix}in">
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.25"/></geometry>
      <material name="synth_orange"><color rgba="0.95 0.55 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.25"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0154167" ixy="0" ixz="0" iyy="0.0154167" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="${prefix}joint" type="prismatic">
    <parent link="${prefix}in"/>
    <child link="${prefix}slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.2" effort="75" velocity="0.5"/>
  </joint>
  <link name="${prefix}slider">
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.2"/></geometry>
      <material name="synth_silver"><color rgba="0.8 0.8 0.82 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00197917" ixy="0" ixz="0" iyy="0.00197917" iyz="0" izz="0.000625"/>
    </inertial>
  </link>
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}slider"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
