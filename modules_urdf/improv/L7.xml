<module name="L7" kind="end_effector" in="in" out="out" price="0">
  <description>Timor module L7 (ID 13); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="13_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="13_distal_connector" frame="out" type="eef" size="3.0" gender="m"/>
  <link name="${prefix}13">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.0039" iyz="0" izz="0.0006"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07150174823" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}13"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.24" rpy="0 0 0"/><parent link="${prefix}13"/><child link="${prefix}out"/></joint>
</module>
