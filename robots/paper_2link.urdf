<?xml version="1.0"?>
<!-- The planar two-link space robot of "Pseudoholonomic Behavior of Planar Space Robots".
     Base: uniform square plate, side 1.275503 m; joint 1 at the midpoint of one edge.
     Links: uniform 1 m rods of 20 kg and 10 kg. All joints revolute about z; the arm
     moves in the xy plane. ixx and iyy do not enter planar motion. -->
<robot name="paper_2link">
  <material name="base_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.9 0.5 0.1 1"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="173.43281"/>
      <inertia ixx="23.5132675" ixy="0" ixz="0" iyy="23.5132675" iyz="0" izz="47.026535"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.275503 1.275503 0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.6377515 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="1.6666666667" iyz="0" izz="1.6666666667"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.08 0.08"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" effort="100" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.8333333333" iyz="0" izz="0.8333333333"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1.0 0.06 0.06"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="end_effector_joint" type="fixed">
    <parent link="link2"/>
    <child link="end_effector"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="end_effector"/>
</robot>
