<module name="i_15" kind="link" in="in" out="out" price="0">
  <description>Timor module I shaped link 0.08-0.08-15 (ID i_15); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="8_0" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="8_1" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}i_15">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.395840674352"/>
      <inertia ixx="0.000989601686" ixy="0" ixz="0" iyy="0.000989601686" iyz="0" izz="0.000494800843"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.15"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0.075" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}i_15"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.075" rpy="0 0 0"/><parent link="${prefix}i_15"/><child link="${prefix}out"/></joint>
</module>
