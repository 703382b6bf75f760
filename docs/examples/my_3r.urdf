<?xml version="1.0"?>
<!-- my_3r: an example "user arm" for docs/examples/your_arm.ipynb.  It is NOT the
     paper's arm bundled with planar-ctrl: a planar 3R chain (revolute joints about z,
     plane of motion x-y) with other link lengths (0.8, 0.6, 0.3 m), distributed link
     masses (2.0, 1.5, 0.5 kg), a yawed first and second joint, the second link drawn
     along its own y axis, a base offset of (0.1, -0.05) m and a tip frame named "ee"
     that is yawed by 0.25 rad.  Modelled on tests/data/planar_3r_other.urdf (same
     numbers), with visuals and colours added for the Meshcat replay.  Gravity is set
     by planar_ctrl (-y); the tip payload is added by ArmModel.from_urdf(payload=...). -->
<robot name="my_3r">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="teal"><color rgba="0.10 0.60 0.60 1"/></material>
  <material name="amber"><color rgba="0.95 0.65 0.10 1"/></material>
  <material name="plum"><color rgba="0.55 0.30 0.65 1"/></material>
  <link name="base">
    <visual>
      <origin xyz="0.1 -0.05 0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <link name="l1">
    <inertial><origin xyz="0.4 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual>
      <origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.8"/></geometry>
      <material name="teal"/>
    </visual>
  </link>
  <link name="l2">
    <inertial><origin xyz="0 0.3 0"/><mass value="1.5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05"/></inertial>
    <visual>
      <origin xyz="0 0.3 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.025" length="0.6"/></geometry>
      <material name="amber"/>
    </visual>
  </link>
  <link name="l3">
    <inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry>
      <material name="plum"/>
    </visual>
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
