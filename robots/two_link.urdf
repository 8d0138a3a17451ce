<?xml version="1.0"?>
<!--
  The planar two-link arm of Van, Ge & Ceglarek (FTISMC), Section 6, Table 1:
    m1 = 2 kg, m2 = 1 kg, l1 = l2 = 0.3 m, I1 = 0.047 kg m^2, I2 = 0.0021 kg m^2.
  The paper does not give the centres of mass: each link's COM is placed at its MIDPOINT
  (x = l/2 = 0.15 m along the link), an assumption of this project.
  The paper's I1, I2 are taken as the inertias about the z axis through each link's COM
  (izz); iyy = izz and ixx = 1e-4 kg m^2 (a thin link along x) so that the tensor is
  physically valid.
  Both joints are revolute about z, the links lie along x; the arm moves in the x-y plane,
  which is vertical in the paper: use gravity (0, -9.81, 0) in the base frame.
  The `tool` link is fixed at the end of link 2 (the end-effector / grasp point).
  Joint limits are not given by the paper; the ones below are generous placeholders
  (+-pi rad, 100 N m, 10 rad/s).
  The <visual> elements (a disc at the base, a 3 cm bar along each link) are for display only
  (Foxglove's URDF layer); the chain builder reads no visual geometry.
-->
<robot name="two_link">
  <material name="base_grey"><color rgba="0.35 0.35 0.35 1"/></material>
  <material name="link_blue"><color rgba="0.2 0.55 0.95 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.45 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>

  <link name="link1">
    <inertial>
      <!-- COM at the midpoint of link 1 (l1 / 2) -->
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.047" iyz="0" izz="0.047"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.03 0.03"/></geometry>
      <material name="link_blue"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="10"/>
  </joint>

  <link name="link2">
    <inertial>
      <!-- COM at the midpoint of link 2 (l2 / 2) -->
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.0021" iyz="0" izz="0.0021"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><box size="0.3 0.025 0.025"/></geometry>
      <material name="link_orange"/>
    </visual>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>

  <link name="tool"/>
</robot>
