<?xml version="1.0"?>
<!-- The seed paper's planar two-link arm.
     Joints rotate about z; the arm moves in the horizontal x-y plane (no gravity in the seed).
     link2: OA = 0.3 m, CoM at 0.15 m, 1.5 kg, Izz about CoM 0.01125 kg m^2 (= m l^2 / 12).
     link3: AB = 0.4 m, CoM at 0.20 m, 2.0 kg, Izz about CoM 0.02667 kg m^2 (= m l^2 / 12).
     The end point B is the fixed frame "tip". Ixx is a small placeholder (slender rods). -->
<robot name="two_link">
  <material name="steel"><color rgba="0.62 0.66 0.72 1"/></material>
  <material name="joint"><color rgba="0.20 0.25 0.30 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.02"/>
      <geometry><cylinder radius="0.04" length="0.04"/></geometry>
      <material name="joint"/>
    </visual>
  </link>

  <joint name="j2" type="revolute">
    <parent link="base"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="1.0e-5" ixy="0" ixz="0" iyy="0.01125" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0"/>
      <geometry><box size="0.3 0.025 0.025"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.2 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1.0e-5" ixy="0" ixz="0" iyy="0.02667" iyz="0" izz="0.02667"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0 0"/>
      <geometry><box size="0.4 0.02 0.02"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tip"/>
</robot>
