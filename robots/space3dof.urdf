<?xml version="1.0"?>
<!--
  The planar 3R space-manipulator prototype of the PMKE paper (Table 3).
  All joint axes are +z; each link lies along its own +x axis.
  Link i: mass m_i, length l_i, barycentric Izz, centre of mass at c_i along x.
  Ixx and Iyy are not given by the paper and never enter planar motion; they are
  small, physically valid values (Iyy = Izz, Ixx = Izz / 20).
  The paper gives no joint limits; the links lie in stacked planes and may fold
  past each other, so the limits are wide: +-2 pi, 10 rad/s.
  Collision geometry: each link a 1 cm thick bar in its own plane, 7 cm above the one before
  (z = 0, 0.07, 0.14 m), so link 3 passes over link 1 with 13 cm to spare (more than the
  default margin and influence distance together), as the stacked links of a real planar
  arm do; an obstacle taller than the stack still stops them all.
-->
<robot name="space3dof">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="joint_dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="link1_blue"><color rgba="0.12 0.38 0.80 1"/></material>
  <material name="link2_red"><color rgba="0.82 0.20 0.18 1"/></material>
  <material name="link3_gold"><color rgba="0.93 0.69 0.13 1"/></material>
  <material name="ee_green"><color rgba="0.10 0.70 0.30 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.08 0.08 0.03"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28319" upper="6.28319" effort="10" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.0950 0 0" rpy="0 0 0"/>
      <mass value="0.615"/>
      <inertia ixx="0.00009055" ixy="0" ixz="0" iyy="0.001811" iyz="0" izz="0.001811"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.02" length="0.03"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.088 0 0" rpy="0 0 0"/>
      <geometry><box size="0.176 0.025 0.015"/></geometry>
      <material name="link1_blue"/>
    </visual>
    <collision>
      <origin xyz="0.088 0 0" rpy="0 0 0"/>
      <geometry><box size="0.176 0.025 0.01"/></geometry>
    </collision>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.176 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28319" upper="6.28319" effort="10" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.0717 0 0" rpy="0 0 0"/>
      <mass value="0.615"/>
      <inertia ixx="0.00015865" ixy="0" ixz="0" iyy="0.003173" iyz="0" izz="0.003173"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.088 0 0" rpy="0 0 0"/>
      <geometry><box size="0.176 0.022 0.015"/></geometry>
      <material name="link2_red"/>
    </visual>
    <collision>
      <origin xyz="0.088 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.176 0.022 0.01"/></geometry>
    </collision>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.176 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.28319" upper="6.28319" effort="10" velocity="10"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.0526 0 0" rpy="0 0 0"/>
      <mass value="0.307"/>
      <inertia ixx="0.00010515" ixy="0" ixz="0" iyy="0.002103" iyz="0" izz="0.002103"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.016" length="0.03"/></geometry>
      <material name="joint_dark"/>
    </visual>
    <visual>
      <origin xyz="0.06875 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1375 0.018 0.015"/></geometry>
      <material name="link3_gold"/>
    </visual>
    <collision>
      <origin xyz="0.06875 0 0.14" rpy="0 0 0"/>
      <geometry><box size="0.1375 0.018 0.01"/></geometry>
    </collision>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="ee"/>
    <origin xyz="0.1375 0 0" rpy="0 0 0"/>
  </joint>

  <link name="ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.012"/></geometry>
      <material name="ee_green"/>
    </visual>
  </link>
</robot>
