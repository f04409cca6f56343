<?xml version="1.0"?>
<robot name="two_arms">
  <link name="torso"><collision><origin xyz="0 0 0.3"/><geometry><box size="0.2 0.3 0.6"/></geometry></collision></link>
  <joint name="l_j1" type="revolute"><parent link="torso"/><child link="l_shoulder"/><origin xyz="0 0.16 0.5"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="l_shoulder"><collision><geometry><sphere radius="0.035"/></geometry></collision></link>
  <joint name="l_j2" type="revolute"><parent link="l_shoulder"/><child link="l_upper"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="l_upper"><collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <joint name="l_j3" type="revolute"><parent link="l_upper"/><child link="l_fore"/><origin xyz="0 0 -0.28"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="l_fore"><collision><origin xyz="0 0 -0.125"/><geometry><box size="0.04 0.04 0.25"/></geometry></collision></link>
  <joint name="r_j1" type="revolute"><parent link="torso"/><child link="r_shoulder"/><origin xyz="0 -0.16 0.5"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="r_shoulder"><collision><geometry><sphere radius="0.035"/></geometry></collision></link>
  <joint name="r_j2" type="revolute"><parent link="r_shoulder"/><child link="r_upper"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="r_upper"><collision><origin xyz="0 0 -0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <joint name="r_j3" type="revolute"><parent link="r_upper"/><child link="r_fore"/><origin xyz="0 0 -0.28"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="r_fore"><collision><origin xyz="0 0 -0.125"/><geometry><box size="0.04 0.04 0.25"/></geometry></collision></link>
</robot>
