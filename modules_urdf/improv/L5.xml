<module name="L5" kind="link" in="in" out="out" price="0">
  <description>Timor module L5 (ID 7); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="7_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="7_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}7">
    <inertial>
      <origin xyz="0 0 0.042" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0003715" ixy="0" ixz="0" iyy="0.0003715" iyz="0" izz="0.000743"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.042" rpy="3.141592653589793 0 0"/>
      <geometry><cylinder radius="0.035" length="0.084"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}7"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.084" rpy="0 0 0"/><parent link="${prefix}7"/><child link="${prefix}out"/></joint>
</module>
