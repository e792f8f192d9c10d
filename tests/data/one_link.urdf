<?xml version="1.0"?>
<!-- One planar link of 0.4 m about z, its tip frame "tip": a spinning cantilever for the damping test. -->
<robot name="one_link">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1e3" upper="1e3" effort="1000" velocity="1000"/>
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
