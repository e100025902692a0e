<?xml version="1.0"?>
<!-- synth module EE1 (seed paper, Table I). Names carry ${prefix}, which assembly replaces. -->
<module name="EE1" kind="end_effector" price="1500" in="in" out="out">
  <description>Revolute end effector, 0.2 m: turns about z; the TCP is its distal end; 75 N m, [-pi, pi].</description>
  <link name="${prefix}in"/>
  <joint name="${prefix}joint" type="revolute">
    <parent link="${prefix}in"/>
    <child link="${prefix}rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="75" velocity="2.0"/>
  </joint>
  <link name="${prefix}rotor">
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
      <mass value="1.0"/>
      <inertia ixx="0.00583333" ixy="0" ixz="0" iyy="0.00583333" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="${prefix}out_fixed" type="fixed">
    <parent link="${prefix}rotor"/>
    <child link="${prefix}out"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="${prefix}out"/>
</module>
