<?xml version="1.0"?>
<!--
  A body with two axisymmetric rotors at its centre of mass, spinning about the body's x and y axes:
  the closed-form case of a spatial connection (robots/README.md).

  Locked inertia about the CoM: isotropic, I = 10 kg·m² (the body's diag(8.5, 8.5, 9) plus the rotors'
  diag(1, 0.5, 0.5) and diag(0.5, 1, 0.5)); rotor axial inertia J = 1 kg·m² = c·I with c = 0.1. With
  both rotors at the CoM the locked inertia does not change as they turn, and zero angular momentum,
  I ω + J (θ̇_x e_x + θ̇_y e_y) = 0, gives the constant connection 𝒜 = −c [e_x, e_y]. A circle of radius
  r in the rotor angles turns the body by 2π(√(1 + c²r²) − 1) about z (r = 1: 3.133777698e-2 rad).
-->
<robot name="twin_rotor">
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="8.5" ixy="0" ixz="0" iyy="8.5" iyz="0" izz="9"/>
    </inertial>
  </link>
  <link name="rotor_x">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
  </link>
  <link name="rotor_y">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="1" iyz="0" izz="0.5"/>
    </inertial>
  </link>
  <link name="end_effector"/>
  <joint name="spin_x" type="continuous">
    <parent link="body"/>
    <child link="rotor_x"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="spin_y" type="continuous">
    <parent link="body"/>
    <child link="rotor_y"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- a mark on the y rotor's rim: its end effector (robot.task = "pose": its attitude turns with both rotors) -->
  <joint name="mark" type="fixed">
    <parent link="rotor_y"/>
    <child link="end_effector"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
