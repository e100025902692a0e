<module name="PB24" kind="joint" in="in" out="out" price="0">
  <description>Timor module PB24 (ID 29); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="29_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="29_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}29_body_1">
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="${prefix}29_body_2">
    <inertial>
      <origin xyz="0 0.0193 0.0833" rpy="-1.5707963267948966 0 0"/>
      <mass value="3.9"/>
      <inertia ixx="0.042799" ixy="0" ixz="0" iyy="0.037801" iyz="0" izz="0.010997"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.015 0.1013" rpy="-1.5707963267948966 0 0"/>
      <geometry><sphere radius="0.09"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 -0.015 0.1013" rpy="-1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.09" length="0.18"/></geometry>
    </collision>
  </link>
  <link name="${prefix}29_body_3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="4e-08" ixy="0" ixz="0" iyy="4e-08" iyz="0" izz="4e-08"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}29_body_1"/></joint>
  <joint name="${prefix}29_joint_1" type="revolute"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}29_body_1"/><child link="${prefix}29_body_2"/><axis xyz="0 0 1"/><limit lower="-2.9671" upper="2.9671" effort="75.504" velocity="1.2566"/><dynamics damping="17.89" friction="6.84"/></joint>
  <joint name="${prefix}29_joint_2" type="revolute"><origin xyz="0 0.1013 0.1013" rpy="-1.5707963267948966 0 0"/><parent link="${prefix}29_body_2"/><child link="${prefix}29_body_3"/><axis xyz="0 0 1"/><limit lower="-2.9671" upper="2.9671" effort="75.504" velocity="1.2566"/><dynamics damping="13.63" friction="6.91"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}29_body_3"/><child link="${prefix}out"/></joint>
</module>
