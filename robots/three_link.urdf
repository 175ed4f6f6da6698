<?xml version="1.0"?>
<robot name="three_link">
<material name="base_grey"><color rgba="0.6 0.6 0.65 1"/></material>
<material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
<material name="link_orange"><color rgba="0.9 0.5 0.1 1"/></material>
<material name="link_green"><color rgba="0.2 0.7 0.3 1"/></material>
<link name="base"><inertial><origin xyz="0.0 0.0 0" rpy="0 0 0"/><mass value="150.0"/><inertia ixx="20" ixy="0" ixz="0" iyy="20" iyz="0" izz="40.0"/></inertial><visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="1.2 1.2 0.1"/></geometry><material name="base_grey"/></visual></link>
<link name="link1"><inertial><origin xyz="0.4 0.0 0" rpy="0 0 0"/><mass value="12.0"/><inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="1.0"/></inertial><visual><origin xyz="0.4 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.06 0.06"/></geometry><material name="link_blue"/></visual></link>
<link name="link2"><inertial><origin xyz="0.35 0.0 0" rpy="0 0 0"/><mass value="8.0"/><inertia ixx="0.3" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.6"/></inertial><visual><origin xyz="0.35 0 0" rpy="0 0 0"/><geometry><box size="0.7 0.06 0.06"/></geometry><material name="link_orange"/></visual></link>
<link name="link3"><inertial><origin xyz="0.25 0.0 0" rpy="0 0 0"/><mass value="4.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.2"/></inertial><visual><origin xyz="0.25 0 0" rpy="0 0 0"/><geometry><box size="0.5 0.06 0.06"/></geometry><material name="link_green"/></visual></link>
<link name="end_effector"/>
<joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.6 0.0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
<joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0.8 0.0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
<joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0.7 0.0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
<joint name="end_effector_joint" type="fixed"><parent link="link3"/><child link="end_effector"/><origin xyz="0.5 0.0 0" rpy="0 0 0"/></joint>
</robot>
