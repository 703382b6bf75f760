<?xml version="1.0"?>
<!-- A planar 4R arm for the tests (links 0.6, 0.5, 0.4, 0.2 m; masses 1, 0.8, 0.5, 0.2 kg at
     the link middles), joints about z: redundant for the tip's (x, y, phi). -->
<robot name="planar_4r">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.3 0 0"/><mass value="1.0"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.25 0 0"/><mass value="0.8"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.017" iyz="0" izz="0.017"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.2 0 0"/><mass value="0.5"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.0067" iyz="0" izz="0.0067"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0.1 0 0"/><mass value="0.2"/>
    <inertia ixx="1e-4" ixy="0" ixz="0" iyy="6.7e-4" iyz="0" izz="6.7e-4"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="200" velocity="20"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.6 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="200" velocity="20"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="200" velocity="20"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="200" velocity="20"/></joint>
  <joint name="jt" type="fixed"><parent link="l4"/><child link="tip"/><origin xyz="0.2 0 0"/></joint>
</robot>
