<?xml version="1.0"?>
<!-- A rigid hub of 0.1 m along x, then the 0.4 m link "arm" (a cantilever clamped at j2) to the frame "tip". -->
<robot name="cantilever">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="hub"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="1000" velocity="1000"/>
  </joint>
  <link name="hub">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="5e-4" iyz="0" izz="5e-4"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="hub"/><child link="arm"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="1000" velocity="1000"/>
  </joint>
  <link name="arm">
    <inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="arm"/><child link="tip"/><origin xyz="0.4 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
