<?xml version="1.0"?>
<robot name="gaitopt_biped">
<link name="torso"><inertial><origin xyz="0 0 0.3" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.6" ixy="0" ixz="0" iyy="0.6" iyz="0" izz="0.009"/></inertial><visual><origin xyz="0 0 0.3" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.6"/></geometry></visual></link>
<link name="left_thigh"><inertial><origin xyz="0 0 -0.15" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.075" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.0045"/></inertial><visual><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></visual></link>
<link name="left_shin"><inertial><origin xyz="0 0 -0.15" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.075" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.0045"/></inertial><visual><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></visual></link>
<link name="left_foot"/>
<joint name="left_hip" type="revolute"><parent link="torso"/><child link="left_thigh"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="150" velocity="25"/></joint>
<joint name="left_knee" type="revolute"><parent link="left_thigh"/><child link="left_shin"/><origin xyz="0 0 -0.3" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="2.6" effort="250" velocity="25"/></joint>
<joint name="left_ankle_fixed" type="fixed"><parent link="left_shin"/><child link="left_foot"/><origin xyz="0 0 -0.3" rpy="0 0 0"/></joint>
<link name="right_thigh"><inertial><origin xyz="0 0 -0.15" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.075" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.0045"/></inertial><visual><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></visual></link>
<link name="right_shin"><inertial><origin xyz="0 0 -0.15" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.075" ixy="0" ixz="0" iyy="0.075" iyz="0" izz="0.0045"/></inertial><visual><origin xyz="0 0 -0.15" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></visual></link>
<link name="right_foot"/>
<joint name="right_hip" type="revolute"><parent link="torso"/><child link="right_thigh"/><origin xyz="0 -0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="150" velocity="25"/></joint>
<joint name="right_knee" type="revolute"><parent link="right_thigh"/><child link="right_shin"/><origin xyz="0 0 -0.3" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="2.6" effort="250" velocity="25"/></joint>
<joint name="right_ankle_fixed" type="fixed"><parent link="right_shin"/><child link="right_foot"/><origin xyz="0 0 -0.3" rpy="0 0 0"/></joint>
</robot>
