<?xml version="1.0"?>
<!--
  A four-joint arm on a 100 kg spacecraft bus, in space: a shoulder that turns about the bus's z axis, a
  shoulder and an elbow that pitch (the elbow's axis rolled by 0.2 rad), and a wrist that rolls. Every
  body has an off-axis CoM and a full inertia tensor; the joint origins carry roll, pitch and yaw. The bus
  is a 1 m cube (drawn with its axes in run.rrd). A loop of the three arm joints turns the bus about any
  axis: experiments/spatial.toml finds one that brings it back.
-->
<robot name="bus_arm">
  <link name="bus">
    <inertial>
      <origin xyz="0.02 -0.01 0.03" rpy="0 0 0"/>
      <mass value="100"/>
      <inertia ixx="18" ixy="0.5" ixz="-0.3" iyy="16" iyz="0.2" izz="14"/>
    </inertial>
    <visual>
      <geometry><box size="1.0 1.0 1.0"/></geometry>
      <material name="gold"><color rgba="0.85 0.7 0.3 1"/></material>
    </visual>
  </link>
  <link name="shoulder">
    <inertial>
      <origin xyz="0.01 0.0 0.07" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.09" ixy="0.002" ixz="0.001" iyy="0.08" iyz="-0.003" izz="0.05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.075"/>
      <geometry><cylinder radius="0.1" length="0.15"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
    </visual>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.5 0.01 0.0" rpy="0 0 0.05"/>
      <mass value="20"/>
      <inertia ixx="0.12" ixy="0.01" ixz="-0.004" iyy="1.7" iyz="0.002" izz="1.68"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.07" length="1.0"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
    </visual>
  </link>
  <link name="forearm">
    <inertial>
      <origin xyz="0.4 0.0 0.02" rpy="0 0 0"/>
      <mass value="12"/>
      <inertia ixx="0.05" ixy="-0.003" ixz="0.002" iyy="0.66" iyz="0.001" izz="0.65"/>
    </inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.05" length="0.8"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
    </visual>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.06 0.01 -0.01" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0.001" izz="0.022"/>
    </inertial>
    <visual>
      <origin xyz="0.06 0 0"/>
      <geometry><box size="0.12 0.1 0.1"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
  </link>
  <link name="tool"/>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="bus"/>
    <child link="shoulder"/>
    <origin xyz="0.3 0.2 0.5" rpy="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="100" velocity="1"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="1"/>
  </joint>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="1.0 0 0" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" effort="100" velocity="1"/>
  </joint>
  <joint name="wrist_roll" type="continuous">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="hand"/>
    <child link="tool"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
  </joint>
</robot>
