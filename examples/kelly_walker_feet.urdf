<?xml version="1.0"?>
<!-- Kelly's five-link walker (examples/kelly_walker.toml: the same torso, thighs and shins) with a light
     foot on an actuated ankle at each shin's tip: a 0.4 kg plate, 0.2 m long, its sole at the ankle's
     height from 0.05 m behind the ankle to 0.15 m ahead (robot.sole in examples/kelly_walker_feet.toml).
     The hips, knees and ankles take their limits from the <limit> tags. -->
<robot name="kelly_walker_feet">
<link name="torso"><inertial><origin xyz="0 0 0.425" rpy="0 0 0"/><mass value="20"/><inertia ixx="2.22" ixy="0" ixz="0" iyy="2.22" iyz="0" izz="0.009"/></inertial><visual><origin xyz="0 0 0.3125" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.625"/></geometry></visual></link>
<link name="left_thigh"><inertial><origin xyz="0 0 -0.163" rpy="0 0 0"/><mass value="6.8"/><inertia ixx="1.08" ixy="0" ixz="0" iyy="1.08" iyz="0" izz="0.00306"/></inertial><visual><origin xyz="0 0 -0.2" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></visual></link>
<link name="left_shin"><inertial><origin xyz="0 0 -0.128" rpy="0 0 0"/><mass value="3.2"/><inertia ixx="0.93" ixy="0" ixz="0" iyy="0.93" iyz="0" izz="0.00144"/></inertial><visual><origin xyz="0 0 -0.2" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></visual></link>
<link name="left_foot"><inertial><origin xyz="0.05 0 0.02" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00135" iyz="0" izz="0.00135"/></inertial><visual><origin xyz="0.05 0 0.01" rpy="0 0 0"/><geometry><box size="0.2 0.05 0.02"/></geometry></visual></link>
<joint name="left_hip" type="revolute"><parent link="torso"/><child link="left_thigh"/><origin xyz="0 0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="300" velocity="25"/></joint>
<joint name="left_knee" type="revolute"><parent link="left_thigh"/><child link="left_shin"/><origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="2.6" effort="300" velocity="25"/></joint>
<joint name="left_ankle" type="revolute"><parent link="left_shin"/><child link="left_foot"/><origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="300" velocity="25"/></joint>
<link name="right_thigh"><inertial><origin xyz="0 0 -0.163" rpy="0 0 0"/><mass value="6.8"/><inertia ixx="1.08" ixy="0" ixz="0" iyy="1.08" iyz="0" izz="0.00306"/></inertial><visual><origin xyz="0 0 -0.2" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></visual></link>
<link name="right_shin"><inertial><origin xyz="0 0 -0.128" rpy="0 0 0"/><mass value="3.2"/><inertia ixx="0.93" ixy="0" ixz="0" iyy="0.93" iyz="0" izz="0.00144"/></inertial><visual><origin xyz="0 0 -0.2" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></visual></link>
<link name="right_foot"><inertial><origin xyz="0.05 0 0.02" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.00135" iyz="0" izz="0.00135"/></inertial><visual><origin xyz="0.05 0 0.01" rpy="0 0 0"/><geometry><box size="0.2 0.05 0.02"/></geometry></visual></link>
<joint name="right_hip" type="revolute"><parent link="torso"/><child link="right_thigh"/><origin xyz="0 -0.1 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="300" velocity="25"/></joint>
<joint name="right_knee" type="revolute"><parent link="right_thigh"/><child link="right_shin"/><origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="2.6" effort="300" velocity="25"/></joint>
<joint name="right_ankle" type="revolute"><parent link="right_shin"/><child link="right_foot"/><origin xyz="0 0 -0.4" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="300" velocity="25"/></joint>
</robot>
