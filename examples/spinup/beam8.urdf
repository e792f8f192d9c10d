<?xml version="1.0"?>
<!-- The 8 m aluminium beam: E = 6.8952e10 Pa, rho = 2766.67 kg/m^3, A = 7.2968e-5 m^2, I = 8.2189e-9 m^4.
     A continuous hub joint about z at the origin; the beam runs along x from the hub to the frame "tip".
     Mass 1.61503 kg (rho A L), centre of mass at L/2, Izz = m L^2 / 12 (the study rebuilds the beam's
     inertia from its section: links.mass = "section"). -->
<robot name="beam8">
  <link name="base"/>
  <joint name="hub" type="continuous">
    <parent link="base"/>
    <child link="beam"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="beam">
    <inertial>
      <origin xyz="4 0 0"/>
      <mass value="1.61503"/>
      <inertia ixx="1.0e-6" ixy="0" ixz="0" iyy="8.61348" iyz="0" izz="8.61348"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="beam"/>
    <child link="tip"/>
    <origin xyz="8 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
