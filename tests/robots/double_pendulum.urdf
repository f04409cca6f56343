<?xml version="1.0"?>
<robot name="double_pendulum">
  <link name="base_link"><collision><origin xyz="0 0 0"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <joint name="swing1" type="continuous"><parent link="base_link"/><child link="link1"/><origin xyz="0 0.08 0"/><axis xyz="0 1 0"/></joint>
  <link name="link1"><collision><origin xyz="0 0 -0.2"/><geometry><box size="0.04 0.04 0.4"/></geometry></collision></link>
  <joint name="swing2" type="continuous"><parent link="link1"/><child link="link2"/><origin xyz="0 0.05 -0.4"/><axis xyz="0 1 0"/></joint>
  <link name="link2"><collision><origin xyz="0 0 -0.15"/><geometry><box size="0.04 0.04 0.3"/></geometry></collision></link>
</robot>
