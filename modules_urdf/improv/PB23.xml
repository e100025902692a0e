<module name="PB23" kind="joint" in="in" out="out" price="0">
  <description>Timor module PB23 (ID 23); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="23_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="23_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}23_body_1">
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.035"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="${prefix}23_body_2">
    <inertial>
      <origin xyz="0 0.0118 0.0628" rpy="-1.5707963267948966 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.01282" ixy="0" ixz="0" iyy="0.0112" iyz="0" izz="0.0032"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0.0748" rpy="-1.5707963267948966 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 -0.015 0.0748" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="${prefix}23_body_3">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.07e-05" ixy="0" ixz="0" iyy="3.07e-05" iyz="0" izz="3.31e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.035"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}23_body_1"/></joint>
  <joint name="${prefix}23_joint_1" type="revolute"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}23_body_1"/><child link="${prefix}23_body_2"/><axis xyz="0 0 1"/><limit lower="-2.9671" upper="2.9671" effort="40.0" velocity="1.2566"/><dynamics damping="4.45" friction="2.12"/></joint>
  <joint name="${prefix}23_joint_2" type="revolute"><origin xyz="0 0.0748 0.0748" rpy="-1.5707963267948966 0 0"/><parent link="${prefix}23_body_2"/><child link="${prefix}23_body_3"/><axis xyz="0 0 1"/><limit lower="-2.9671" upper="2.9671" effort="40.0" velocity="1.2566"/><dynamics damping="4.67" friction="2.33"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}23_body_3"/><child link="${prefix}out"/></joint>
</module>
