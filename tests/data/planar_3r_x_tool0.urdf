<?xml version="1.0"?>
<!-- A 3R arm drawn the usual way for a vertical plane in a z-up world: joints turn about +x,
     links along y (0.7, 0.5, 0.25 m), and the tip frame tool0 is a fixed child with no
     rotation, so its x axis is the joint axis (issue 20: phi read 0 for every pose). -->
<robot name="planar_3r_x_tool0">
  <link name="base_link"/>
  <link name="link1"><inertial><origin xyz="0 0.35 0"/><mass value="1.5"/>
    <inertia ixx="0.06" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="0.06"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0.25 0"/><mass value="1.2"/>
    <inertia ixx="0.025" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="0.025"/></inertial></link>
  <link name="link3"><inertial><origin xyz="0 0.125 0"/><mass value="0.9"/>
    <inertia ixx="5e-3" ixy="0" ixz="0" iyy="5e-4" iyz="0" izz="5e-3"/></inertial></link>
  <link name="tool0"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="5"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0.7 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="5"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 0.5 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="50" velocity="5"/></joint>
  <joint name="tool0_joint" type="fixed"><parent link="link3"/><child link="tool0"/>
    <origin xyz="0 0.25 0" rpy="0 0 0"/></joint>
</robot>
