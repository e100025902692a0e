<?xml version="1.0"?>
<!-- synth module J1 (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="J1" kind="joint" price="3200" in="in" out="out">
  <description>Revolute joint, 0.25 m: turns the out frame about the in frame's z axis; 80 N m, [-pi, pi].</description>
  <link name="${prefix}in"/>
  <joint name="${prefix}joint" type="revolute">
    <parent link="${prefix}in"/>
    <child link="${prefix}rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="80" velocity="2.0"/>
  </joint>
  <link name="${prefix}rotor">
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
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}rotor"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.25" rpy="0 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
