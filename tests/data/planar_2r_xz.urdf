<?xml version="1.0"?>
<!-- A planar 2R arm in the world's x-z plane (joints about y, z up; links 0.5 and 0.4 m,
     1 and 0.6 kg at the link middles), for the tests: plane x = world -x, y = world +z. -->
<robot name="planar_2r_xz">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.25 0 0"/><mass value="1.0"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.021" iyz="0" izz="0.021"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="0.6"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 1 0"/><limit lower="-3.2" upper="3.2" effort="100" velocity="20"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3.2" upper="3.2" effort="100" velocity="20"/></joint>
  <joint name="jt" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.4 0 0"/></joint>
</robot>
