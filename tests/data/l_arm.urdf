<?xml version="1.0"?>
<!-- Two links in an L (link1 along x, link2 along y at q = 0), both joints about z: a horizontal arm
     that gravity (-z) bends out of its plane and twists (link1). Inertias are placeholders. -->
<robot name="l_arm">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="1000" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="1000" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0.2 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.013" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.013"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0 0.4 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
