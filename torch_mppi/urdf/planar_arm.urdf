<?xml version="1.0"?>
<!-- A 3-link planar arm for torch_mppi (kinematic, joint-velocity controlled).
     Frames follow torch_mppi/urdfs.py: the plane of motion (x right, y up) is the world's x-z plane,
     every joint turns about the world's -y axis (counter-clockwise in the plane), and at zero angles the
     arm points along +x. Link lengths 0.5, 0.4, 0.3 m; the end effector is the link "tip". -->
<robot name="planar_arm">
  <material name="base"><color rgba="0.35 0.45 0.6 1"/></material>
  <material name="link"><color rgba="0.8 0.47 0.13 1"/></material>
  <material name="tip"><color rgba="0.8 0.2 0.2 1"/></material>
  <link name="base">
    <visual><geometry><box size="0.2 0.2 0.1"/></geometry><material name="base"/></visual>
  </link>
  <link name="link1">
    <visual><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.5"/></geometry><material name="link"/></visual>
  </link>
  <link name="link2">
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.4"/></geometry><material name="link"/></visual>
  </link>
  <link name="link3">
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="0.3"/></geometry><material name="link"/></visual>
  </link>
  <link name="tip">
    <visual><geometry><sphere radius="0.04"/></geometry><material name="tip"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><axis xyz="0 -1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.8" upper="2.8" effort="10" velocity="2.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0.4 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.8" upper="2.8" effort="10" velocity="2.0"/>
  </joint>
  <joint name="tip" type="fixed">
    <parent link="link3"/><child link="tip"/><origin xyz="0.3 0 0"/>
  </joint>
</robot>
