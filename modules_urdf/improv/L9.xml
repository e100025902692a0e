<module name="L9" kind="link" in="in" out="out" price="0">
  <description>Timor module L9 (ID 15); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="15_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="15_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}15">
    <inertial>
      <origin xyz="-0.00018 0.0477 0.071" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.013909" ixy="3e-06" ixz="6e-06" iyy="0.010894" iyz="-0.005211" izz="0.003893"/>
    </inertial>
    <visual>
      <origin xyz="0 0.1013 0.1199" rpy="1.5707963267948966 0 0"/>
      <geometry><mesh filename="STLfiles/L9.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.005079623817 0.019133154974 0.0475039" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.065699762003" length="0.0854918"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.005656049628 0.098715096809 0.091893173352" rpy="0.033320480532464294 -1.505609268788295 1.5707963267948966"/>
      <geometry><cylinder radius="0.069720569584" length="0.059474526365"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}15"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0.1013 0.1199" rpy="1.5707963267948966 0 0"/><parent link="${prefix}15"/><child link="${prefix}out"/></joint>
</module>
