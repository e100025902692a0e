<module name="l_30" kind="link" in="in" out="out" price="0">
  <description>Timor module L shaped link 0.1-0.08-30 (ID l_30); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="8_0" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="8_1" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}l_30">
    <inertial>
      <origin xyz="0.1125 0 0.0875" rpy="0 0 0"/>
      <mass value="1.055575131606"/>
      <inertia ixx="0.001869247629" ixy="0" ixz="-0.001484402529" iyy="0.011765264488" iyz="0" izz="0.011215485773"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.15 0 0.1" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}l_30"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0.3 0 0.1" rpy="0 1.5707963267948966 0"/><parent link="${prefix}l_30"/><child link="${prefix}out"/></joint>
</module>
