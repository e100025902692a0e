<module name="L11" kind="end_effector" in="in" out="out" price="0">
  <description>Timor module L11 (ID 101); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="101_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="101_distal_connector" frame="out" type="eef" size="1.0" gender="m"/>
  <link name="${prefix}101">
    <inertial>
      <origin xyz="0 0 0.04286625" rpy="0 0 0"/>
      <mass value="0.347"/>
      <inertia ixx="0.00085927" ixy="0" ixz="0" iyy="0.00085927" iyz="0" izz="6.849e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="STLfiles/L11.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 -2.25e-09 0.044999" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.022624881314" length="0.0200036"/></geometry>
    </collision>
    <collision>
      <origin xyz="1.4008186e-05 2.832314e-06 0.06950945" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.016146086478" length="0.0290605"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.0246" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.022623863813" length="0.0208"/></geometry>
    </collision>
    <collision>
      <origin xyz="-1.5e-08 6.3837e-08 0.00709996413" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.022619406856" length="0.014201271739"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}101"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.068" rpy="0 0 0"/><parent link="${prefix}101"/><child link="${prefix}out"/></joint>
</module>
