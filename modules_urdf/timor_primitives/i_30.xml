<module name="i_30" kind="link" in="in" out="out" price="0">
  <description>Timor module I shaped link 0.08-0.08-30 (ID i_30); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="8_0" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="8_1" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}i_30">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.791681348705"/>
      <inertia ixx="0.006432410958" ixy="0" ixz="0" iyy="0.006432410958" iyz="0" izz="0.000989601686"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0.15" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}i_30"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.15" rpy="0 0 0"/><parent link="${prefix}i_30"/><child link="${prefix}out"/></joint>
</module>
