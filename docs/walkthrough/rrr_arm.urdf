<?xml version="1.0"?>
<!--
  The arm of docs/walkthrough.md ("add your own arm and object"), used nowhere else in the project:
  a planar arm with three revolute joints about z, links along x, moving in the world x-y plane
  (gravity (0, -9.81, 0)). Link lengths 0.25, 0.2, 0.1 m; masses 1.2, 0.8, 0.3 kg, each centre of mass
  at its link's midpoint, izz = iyy = m l^2 / 12 (a thin rod), ixx = 1e-4 kg m^2 so that the tensor is
  physically valid. The `gripper` frame is fixed at the end of link 3, its x axis along the link.
  Limits: +-3 rad, 40 / 20 / 10 N m, 5 rad/s.
-->
<robot name="rrr_arm">
  <link name="mount"/>

  <joint name="shoulder" type="revolute">
    <parent link="mount"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="40" velocity="5"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.00625" iyz="0" izz="0.00625"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="20" velocity="5"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.0026667" iyz="0" izz="0.0026667"/>
    </inertial>
  </link>

  <joint name="wrist" type="revolute">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="5"/>
  </joint>

  <link name="hand">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="0.00025" iyz="0" izz="0.00025"/>
    </inertial>
  </link>

  <joint name="gripper_joint" type="fixed">
    <parent link="hand"/>
    <child link="gripper"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>

  <link name="gripper"/>
</robot>
