<module name="eef" kind="end_effector" in="in" out="out" price="0">
  <description>Timor module Demo EEF (ID eef); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="robot2eef" frame="in" type="default" size="0.08" gender="f"/>
  <connector name="end_effector" frame="out" type="eef" size="" gender="m"/>
  <link name="${prefix}EEF">
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.016" length="0.032"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}EEF"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0.04" rpy="0 0 0"/><parent link="${prefix}EEF"/><child link="${prefix}out"/></joint>
</module>
