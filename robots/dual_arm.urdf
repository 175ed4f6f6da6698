<?xml version="1.0"?>
<!-- A dual-arm free-floating spacecraft: a square base (side 1.2 m, 150 kg) with two planar
     two-link arms on its front face, 0.5 m apart, both mounted yawed outward by 0.3 rad. Joints in
     depth-first order: right_shoulder, right_elbow, left_shoulder, left_elbow. End effectors:
     right_tool and left_tool. ixx and iyy do not enter planar motion. -->
<robot name="dual_arm">
  <material name="base_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="right_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="left_orange"><color rgba="0.9 0.5 0.1 1"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="150"/>
      <inertia ixx="18" ixy="0" ixz="0" iyy="18" iyz="0" izz="36"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 1.2 0.1"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="right_shoulder" type="revolute">
    <parent link="base"/>
    <child link="right_upper"/>
    <origin xyz="0.6 -0.25 0" rpy="0 0 -0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="right_upper">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1 0.08 0.08"/></geometry>
      <material name="right_blue"/>
    </visual>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper"/>
    <child link="right_fore"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="right_fore">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.00426667" ixy="0" ixz="0" iyy="0.426667" iyz="0" izz="0.426667"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><box size="0.8 0.08 0.08"/></geometry>
      <material name="right_blue"/>
    </visual>
  </link>
  <link name="right_tool"/>
  <joint name="right_tool_joint" type="fixed">
    <parent link="right_fore"/>
    <child link="right_tool"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>

  <joint name="left_shoulder" type="revolute">
    <parent link="base"/>
    <child link="left_upper"/>
    <origin xyz="0.6 0.25 0" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="left_upper">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="1 0.08 0.08"/></geometry>
      <material name="left_orange"/>
    </visual>
  </link>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper"/>
    <child link="left_fore"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="left_fore">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.00426667" ixy="0" ixz="0" iyy="0.426667" iyz="0" izz="0.426667"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><box size="0.8 0.08 0.08"/></geometry>
      <material name="left_orange"/>
    </visual>
  </link>
  <link name="left_tool"/>
  <joint name="left_tool_joint" type="fixed">
    <parent link="left_fore"/>
    <child link="left_tool"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
  </joint>
</robot>
