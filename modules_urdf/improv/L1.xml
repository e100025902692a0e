<module name="L1" kind="link" in="in" out="out" price="0">
  <description>Timor module L1 (ID 4); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="4_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="4_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}4">
    <inertial>
      <origin xyz="0 -0.175 0.0132" rpy="0 0 0"/>
      <mass value="1.62"/>
      <inertia ixx="0.074338" ixy="1e-06" ixz="-6e-06" iyy="0.017132" iyz="0.003742" izz="0.074338"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.35 0" rpy="-3.141592653589793 0 0"/>
      <geometry><mesh filename="STLfiles/L1.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="-5.4196858e-05 -0.286187383945 0.014739742845" rpy="-0.003848114609409467 1.3379343224651228 1.5707963267948966"/>
      <geometry><cylinder radius="0.058486312996" length="0.242547195055"/></geometry>
    </collision>
    <collision>
      <origin xyz="-5.448654e-06 -0.060526 0.012529314147" rpy="1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.060232833597" length="0.228948"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}4"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 -0.35 0" rpy="-3.141592653589793 0 0"/><parent link="${prefix}4"/><child link="${prefix}out"/></joint>
</module>
