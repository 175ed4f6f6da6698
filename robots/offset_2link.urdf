<?xml version="1.0"?>
<robot name="offset_2link">
<link name="base"><inertial><origin xyz="0.05 -0.08 0" rpy="0 0 0"/><mass value="120.0"/><inertia ixx="15" ixy="0" ixz="0" iyy="15" iyz="0" izz="30.0"/></inertial><visual><geometry><box size="0.2 0.05 0.05"/></geometry></visual></link>
<link name="link1"><inertial><origin xyz="0.55 0.07 0" rpy="0 0 0"/><mass value="15.0"/><inertia ixx="0.6" ixy="0" ixz="0" iyy="0.6" iyz="0" izz="1.2"/></inertial><visual><geometry><box size="0.2 0.05 0.05"/></geometry></visual></link>
<link name="link2"><inertial><origin xyz="0.35 -0.06 0" rpy="0 0 0"/><mass value="25.0"/><inertia ixx="1.25" ixy="0" ixz="0" iyy="1.25" iyz="0" izz="2.5"/></inertial><visual><geometry><box size="0.2 0.05 0.05"/></geometry></visual></link>
<link name="end_effector"/>
<joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/><origin xyz="0.6 0.2 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
<joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="1.1 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
<joint name="end_effector_joint" type="fixed"><parent link="link2"/><child link="end_effector"/><origin xyz="0.9 0.05 0" rpy="0 0 0"/></joint>
</robot>
