<module name="L2" kind="link" in="in" out="out" price="0">
  <description>Timor module L2 (ID 5); author Matthias Mayer, Stefan Liu; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="5_proximal_connector" frame="in" type="schunk" size="1.0" gender="f"/>
  <connector name="5_distal_connector" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}5">
    <inertial>
      <origin xyz="-0.00018 0.0477 0.071" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.013909" ixy="3e-06" ixz="6e-06" iyy="0.010894" iyz="-0.005211" izz="0.003893"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0748 0.1999" rpy="1.5707963267948966 0 0"/>
      <geometry><mesh filename="STLfiles/L2.stl" scale="1.0 1.0 1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.00036407975 0.017337404851 0.008159" rpy="0 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.067423601017" length="0.0962"/></geometry>
    </collision>
    <collision>
      <origin xyz="2.17333e-06 0.08167225 0.186850529399" rpy="1.5707963267948966 -1.5707963267948966 0"/>
      <geometry><cylinder radius="0.055926308019" length="0.0488073"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.001417956693 0.068784884393 0.097522668664" rpy="-3.1094636061943888 -0.3558055158015502 -1.5707963267948966"/>
      <geometry><cylinder radius="0.039877452544" length="0.105875550881"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}5"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0.0748 0.1999" rpy="1.5707963267948966 0 0"/><parent link="${prefix}5"/><child link="${prefix}out"/></joint>
</module>
