<module name="l_45" kind="link" in="in" out="out" price="0">
  <description>Timor module L shaped link 0.1-0.08-45 (ID l_45); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="8_0" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="8_1" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}l_45">
    <inertial>
      <origin xyz="0.184090909091 0 0.090909090909" rpy="0 0 0"/>
      <mass value="1.451415805958"/>
      <inertia ixx="0.002409030367" ixy="0" ixz="-0.00242902232" iyy="0.032636863681" iyz="0" izz="0.032042103072"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.225 0 0.1" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.45"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}l_45"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0.45 0 0.1" rpy="0 1.5707963267948966 0"/><parent link="${prefix}l_45"/><child link="${prefix}out"/></joint>
</module>
