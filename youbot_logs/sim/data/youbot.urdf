<?xml version="1.0"?>
<!--
  KUKA youBot base for youbot-logs (written by the project; no youBot model ships with pybullet).

  REP-103 body axes: x forward, y left, z up. The link origin is the base centre, 0.096 m above
  the floor; the simulator moves the base kinematically (reset pose + collision check), so the
  mass only makes pybullet report contacts with the static walls.

  Collision: the base box only (0.57 x 0.36 x 0.10 m). Visual only: the base, four mecanum
  wheels (radius 0.05 m, at +-0.228 m forward and +-0.1585 m sideways: the TRS figures
  (+-0.1585, +-0.228) are in V-REP's frame, whose forward axis is -y) and the Hokuyo, whose scan
  plane is 0.174 m above the floor (0.078 m above the base centre, above the base box).
-->
<robot name="youbot_base">
  <material name="orange"><color rgba="1.0 0.55 0.0 1.0"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1.0"/></material>
  <material name="grey"><color rgba="0.4 0.4 0.4 1.0"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="20.0"/>
      <inertia ixx="0.2327" ixy="0" ixz="0" iyy="0.558" iyz="0" izz="0.7575"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.57 0.36 0.10"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.57 0.36 0.10"/></geometry>
      <material name="orange"/>
    </visual>
    <visual>
      <origin xyz="0.228 0.1585 -0.046" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="0.228 -0.1585 -0.046" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.228 0.1585 -0.046" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.228 -0.1585 -0.046" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.07"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.078" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.04"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
</robot>
