<?xml version="1.0"?>
<robot name="mobile_torso">
  <link name="base_link"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.5 0.4 0.2"/></geometry></collision></link>
  <joint name="torso_lift" type="prismatic"><parent link="base_link"/><child link="torso"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="0" upper="0.3" velocity="0.1"/></joint>
  <link name="torso"><collision><origin xyz="0 0 0.25"/><geometry><box size="0.1 0.1 0.5"/></geometry></collision></link>
  <joint name="shoulder_pan" type="revolute"><parent link="torso"/><child link="shoulder"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1"/></joint>
  <link name="shoulder"><collision><origin xyz="0 0 0"/><geometry><cylinder radius="0.03" length="0.02"/></geometry></collision></link>
  <joint name="shoulder_lift" type="revolute"><parent link="shoulder"/><child link="upper_arm"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" velocity="1"/></joint>
  <link name="upper_arm"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.45 0.05 0.05"/></geometry></collision></link>
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="1"/></joint>
  <link name="forearm"><collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.04 0.04"/></geometry></collision></link>
</robot>
