<module name="Base" kind="base" in="in" out="out" price="0">
  <description>Timor module Base (ID base); author Jonathan Külz; affiliation Technical University of Munich; date 2022-09-15; email jonathan.kuelz@tum.de; imported from modules.json</description>
  <connector name="base" frame="in" type="base" size="0.08" gender="f"/>
  <connector name="base2robot" frame="out" type="default" size="0.08" gender="m"/>
  <link name="${prefix}base">
    <collision>
      <origin xyz="0 0 0.05" rpy="1.5707963267948966 0 1.5707963267948966"/>
      <geometry><cylinder radius="0.070710678119" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}base"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0.05 0 0.05" rpy="-3.141592653589793 -1.5707963267948966 0"/><parent link="${prefix}base"/><child link="${prefix}out"/></joint>
</module>
