<module name="J2" kind="joint" in="in" out="out" price="0">
  <description>Timor module Revolute Joint (ID J2); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="J2_proximal" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="J2_distal" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}J2_distal">
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="0.395840674352"/>
      <inertia ixx="0.000989601686" ixy="0" ixz="0" iyy="0.000989601686" iyz="0" izz="0.000494800843"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="${prefix}J2_proximal">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.395840674352"/>
      <inertia ixx="0.000989601686" ixy="0" ixz="0" iyy="0.000989601686" iyz="0" izz="0.000494800843"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.15"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0.075" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}J2_proximal"/></joint>
  <joint name="${prefix}Revolute" type="revolute"><origin xyz="0 0 0.075" rpy="0 1.5707963267948966 0"/><parent link="${prefix}J2_proximal"/><child link="${prefix}J2_distal"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" effort="1000.0" velocity="10.0"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.15" rpy="0 0 0"/><parent link="${prefix}J2_distal"/><child link="${prefix}out"/></joint>
</module>
