<?xml version="1.0"?>
<!--
  TurtleBot3 Waffle Pi for tihdp, written from ROBOTIS' published specifications:
  base 281 x 306 x 141 mm (L x W x H), mass 1.8 kg, wheel radius 0.033 m, wheel separation 0.287 m.

  Like ManiSkill's mobile bases, the robot hovers on three dummy joints driven as a planar base:
  root_x_axis_joint (prismatic, world x), root_y_axis_joint (prismatic, world y) and
  root_z_rotation_joint (revolute, yaw). The differential-drive controller sets their velocity
  targets from (v, omega). The chassis collision box starts 10 mm above the ground so that it never
  touches the floor (a box resting on the floor while the joints hold its height would get huge
  contact friction). Wheels and caster are visual only and carry no mass of their own: the whole
  1.8 kg sits in base_link.
-->
<robot name="turtlebot3_waffle_pi">
  <link name="root"/>
  <link name="root_arm_1_link_1">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
  <link name="root_arm_1_link_2">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>

  <joint name="root_x_axis_joint" type="prismatic">
    <parent link="root"/>
    <child link="root_arm_1_link_1"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="10"/>
  </joint>
  <joint name="root_y_axis_joint" type="prismatic">
    <parent link="root_arm_1_link_1"/>
    <child link="root_arm_1_link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1000" upper="1000" effort="1000" velocity="10"/>
  </joint>
  <joint name="root_z_rotation_joint" type="continuous">
    <parent link="root_arm_1_link_2"/>
    <child link="base_link"/>
    <axis xyz="0 0 1"/>
  </joint>

  <!-- Chassis: 0.281 m along x (forward), 0.306 m along y, 0.141 m high, bottom 10 mm above the floor. -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0805" rpy="0 0 0"/>
      <mass value="1.8"/>
      <!-- solid box: ixx = m (w^2 + h^2) / 12, iyy = m (l^2 + h^2) / 12, izz = m (l^2 + w^2) / 12 -->
      <inertia ixx="0.017028" ixy="0" ixz="0" iyy="0.014827" iyz="0" izz="0.025890"/>
    </inertial>
    <collision name="chassis">
      <origin xyz="0 0 0.0805" rpy="0 0 0"/>
      <geometry><box size="0.281 0.306 0.141"/></geometry>
    </collision>
    <visual name="chassis">
      <origin xyz="0 0 0.0805" rpy="0 0 0"/>
      <geometry><box size="0.281 0.306 0.141"/></geometry>
      <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
    </visual>
    <!-- Drive wheels (visual only): radius 0.033 m, separation 0.287 m, axle 0.064 m behind the centre. -->
    <visual name="wheel_left">
      <origin xyz="-0.064 0.1435 0.033" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
      <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
    <visual name="wheel_right">
      <origin xyz="-0.064 -0.1435 0.033" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
      <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
    <!-- Front marker so the heading is visible from above. -->
    <visual name="heading_marker">
      <origin xyz="0.12 0 0.1525" rpy="0 0 0"/>
      <geometry><box size="0.03 0.1 0.003"/></geometry>
      <material name="orange"><color rgba="1.0 0.55 0.1 1"/></material>
    </visual>
  </link>
</robot>
