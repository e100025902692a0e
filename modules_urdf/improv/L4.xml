<module name="L4" kind="link" in="in" out="out" price="0">
  <description>Timor module L4 (ID 6); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="6_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="6_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.000174" ixy="0" ixz="0" iyy="0.000174" iyz="0" izz="6.4e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.032" rpy="3.141592653589793 0 0"/>
      <geometry><cylinder radius="0.035" length="0.064"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}6"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.064" rpy="0 0 0"/><parent link="${prefix}6"/><child link="${prefix}out"/></joint>
</module>
