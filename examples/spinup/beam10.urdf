<?xml version="1.0"?>
<!-- The 10 m beam of Simo and Vu-Quoc: EA = 2.8e7 N, EI = 1.4e4 N m^2, rho A = 1.2 kg/m.
     A continuous hub joint about z at the origin; the beam runs along x from the hub to the frame "tip".
     Mass 12 kg (rho A L), centre of mass at L/2, Izz = m L^2 / 12 (the study rebuilds the beam's
     inertia from its section: links.mass = "section"). -->
<robot name="beam10">
  <link name="base"/>
  <joint name="hub" type="continuous">
    <parent link="base"/>
    <child link="beam"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="beam">
    <inertial>
      <origin xyz="5 0 0"/>
      <mass value="12"/>
      <inertia ixx="1.0e-6" ixy="0" ixz="0" iyy="100" iyz="0" izz="100"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="beam"/>
    <child link="tip"/>
    <origin xyz="10 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
