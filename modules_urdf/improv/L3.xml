<module name="L3" kind="end_effector" in="in" out="out" price="0">
  <description>Timor module L3 (ID 12); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="12_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="12_distal_connector" frame="out" type="eef" size="1.0" gender="m"/>
  <link name="${prefix}12">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.0039" iyz="0" izz="0.0006"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.163" rpy="0 0 0"/>
      <geometry><mesh filename="STLfiles/L3.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00018055 0.013276125 0.128370001252" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.021856105423" length="0.069260002503"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.024397902245 0.047111" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.047296528232" length="0.094222"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.0142511495 0.128381451252" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.021036363563" length="0.069237102503"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.025236954 0.0471167" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.046854172174" length="0.0942334"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}12"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.163" rpy="0 0 0"/><parent link="${prefix}12"/><child link="${prefix}out"/></joint>
</module>
