<?xml version="1.0"?>
<!-- A planar three-link arm (joints about z) for the free-body and IK tests. -->
<robot name="three_link">
  <link name="base"/>
  <joint name="q1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="10"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.12 0.01 0"/><mass value="1.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0062"/></inertial>
  </link>
  <joint name="q2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.25 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="10"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.9"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/></inertial>
  </link>
  <joint name="q3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="10"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0.08 0 0"/><mass value="0.5"/>
      <inertia ixx="5e-5" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="l3"/><child link="tool"/>
    <origin xyz="0.15 0 0"/>
  </joint>
  <link name="tool"/>
</robot>
