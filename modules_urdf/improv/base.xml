<module name="base" kind="base" in="in" out="out" price="0">
  <description>Timor module base (ID 1); author Matthias Mayer; affiliation Technical University of Munich; date 2023-01-30; email matthias.mayer@tum.de; imported from modules.json</description>
  <connector name="base" frame="in" type="base" size="" gender="f"/>
  <connector name="base_out" frame="out" type="schunk" size="1.0" gender="m"/>
  <link name="${prefix}1">
  </link>
  <link name="${prefix}in"/>
  <link name="${prefix}out"/>
  <joint name="${prefix}in_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}in"/><child link="${prefix}1"/></joint>
  <joint name="${prefix}out_joint" type="fixed"><origin xyz="0 0 0" rpy="0 0 0"/><parent link="${prefix}1"/><child link="${prefix}out"/></joint>
</module>
