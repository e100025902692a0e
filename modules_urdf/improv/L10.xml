<module name="L10" kind="end_effector" in="in" out="out" price="0">
  <description>Timor module L10 (ID 16); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="16_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="16_distal_connector" frame="out" type="eef" size="1.0" gender="m"/>
  <link name="${prefix}16">
    <inertial>
      <origin xyz="0 0 0.0256" rpy="0 0 0"/>
      <mass value="0.244"/>
      <inertia ixx="0.0001303" ixy="0" ixz="0" iyy="0.0001303" iyz="0" izz="0.0001148"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0425" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.085"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}16"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.085" rpy="0 0 0"/><parent link="${prefix}16"/><child link="${prefix}out"/></joint>
</module>
