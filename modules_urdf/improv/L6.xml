<module name="L6" kind="link" in="in" out="out" price="0">
  <description>Timor module L6 (ID 8); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="8_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="8_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}8">
    <inertial>
      <origin xyz="0 0 0.052" rpy="0 0 0"/>
      <mass value="0.19"/>
      <inertia ixx="0.000555" ixy="0" ixz="0" iyy="0.000555" iyz="0" izz="8.5e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.052" rpy="3.141592653589793 0 0"/>
      <geometry><cylinder radius="0.035" length="0.104"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}8"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.104" rpy="0 0 0"/><parent link="${prefix}8"/><child link="${prefix}out"/></joint>
</module>
