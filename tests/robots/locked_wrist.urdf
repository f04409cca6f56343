<?xml version="1.0"?>
<robot name="locked_wrist">
  <link name="base_link"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
  <link name="link1"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" velocity="0"/></joint>
  <link name="link2"><collision><origin xyz="0 0 0.15"/><geometry><box size="0.06 0.06 0.3"/></geometry></collision></link>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="0.5" upper="0.5" velocity="1"/></joint>
  <link name="link3"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.05 0.05 0.2"/></geometry></collision></link>
  <joint name="j4" type="continuous"><parent link="link3"/><child link="tool"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/></joint>
  <link name="tool"><collision><origin xyz="0 0 0"/><geometry><box size="0.12 0.02 0.02"/></geometry></collision></link>
</robot>
