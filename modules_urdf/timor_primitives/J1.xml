<module name="J1" kind="joint" in="in" out="out" price="0">
  <description>Timor module Prismatic Joint (ID J1); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="J1_proximal" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="J1_distal" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}J1_distal">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.337784042114"/>
      <inertia ixx="0.001261060424" ixy="0" ixz="0" iyy="0.001261060424" iyz="0" izz="0.000270227234"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.032" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="${prefix}J1_proximal">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.263893782902"/>
      <inertia ixx="0.0003848451" ixy="0" ixz="0" iyy="0.0003848451" iyz="0" izz="0.000329867229"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0.05" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}J1_proximal"/></joint>
  <joint name="${prefix}Prismatic" type="prismatic"><origin xyz="0 0 0.05" rpy="0 0 0"/><parent link="${prefix}J1_proximal"/><child link="${prefix}J1_distal"/><axis xyz="0 0 1"/><limit lower="0" upper="0.06" effort="1000.0" velocity="1000.0"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.1" rpy="0 0 0"/><parent link="${prefix}J1_distal"/><child link="${prefix}out"/></joint>
</module>
