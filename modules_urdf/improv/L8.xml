<module name="L8" kind="link" in="in" out="out" price="0">
  <description>Timor module L8 (ID 14); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="14_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="14_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}14">
    <inertial>
      <origin xyz="0 -0.175 0.0132" rpy="0 0 0"/>
      <mass value="1.62"/>
      <inertia ixx="0.074338" ixy="1e-06" ixz="-6e-06" iyy="0.017132" iyz="0.003742" izz="0.074338"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.2 0" rpy="-3.141592653589793 0 0"/>
      <geometry><mesh filename="STLfiles/L8.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="1.985e-05 -0.1000131 -0.004247991761" rpy="1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.064846454441" length="0.2962122"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}14"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 -0.2 0" rpy="-3.141592653589793 0 0"/><parent link="${prefix}14"/><child link="${prefix}out"/></joint>
</module>
