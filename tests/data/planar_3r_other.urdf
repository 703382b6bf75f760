<?xml version="1.0"?>
<!-- A user arm unlike the paper's: other link lengths, a yawed first joint, a
     link along y in its frame, a base offset and a tip frame with a yaw. -->
<robot name="other_3r">
  <link name="base"/>
  <link name="l1">
    <inertial><origin xyz="0.4 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0.4 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.8"/></geometry></visual>
  </link>
  <link name="l2">
    <inertial><origin xyz="0 0.3 0"/><mass value="1.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/></inertial>
  </link>
  <link name="l3">
    <inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="ee"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="10"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.8 0 0" rpy="0 0 -0.2"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="100" velocity="10"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0 0.6 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="20" velocity="10"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="l3"/><child link="ee"/>
    <origin xyz="0.3 0 0" rpy="0 0 0.25"/>
  </joint>
</robot>
