<?xml version="1.0"?>
<!-- synth module EE2 (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="EE2" kind="end_effector" price="1200" in="in" out="out">
  <description>Prismatic end effector, 0.2 m housing: slides the TCP along z by q; 70 N, [0, 0.1] m.</description>
  <link name="${prefix}in">
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="synth_green"><color rgba="0.2 0.7 0.3 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.00466667" ixy="0" ixz="0" iyy="0.00466667" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="${prefix}joint" type="prismatic">
    <parent link="${prefix}in"/>
    <child link="${prefix}slider"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.1" effort="70" velocity="0.5"/>
  </joint>
  <link name="${prefix}slider">
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="synth_silver"><color rgba="0.8 0.8 0.82 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.000291667" ixy="0" ixz="0" iyy="0.000291667" iyz="0" izz="0.00025"/>
    </inertial>
  </link>
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}slider"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
