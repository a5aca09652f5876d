<?xml version='1.0' encoding='utf-8'?>
<robot name="two_link_planar">
  <link name="base">
    <visual name="base_visual">
      <geometry>
        <box size="0.08 0.08 0.04"/>
      </geometry>
      <material name="grey">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="14.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual name="link1_bar">
      <geometry>
        <cylinder radius="0.02" length="0.4432"/>
      </geometry>
      <origin xyz="0.2216 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="grey">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <visual name="link1_mass">
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
      <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <material name="orange">
        <color rgba="0.9 0.5 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual name="link2_bar">
      <geometry>
        <cylinder radius="0.02" length="0.4432"/>
      </geometry>
      <origin xyz="0.2216 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="grey">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <visual name="link2_mass">
      <geometry>
        <sphere radius="0.035"/>
      </geometry>
      <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <material name="orange">
        <color rgba="0.9 0.5 0.1 1.0"/>
      </material>
    </visual>
  </link>
  <link name="tool"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="1000.0" velocity="10.0" lower="-3.141592653589793" upper="3.141592653589793"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0.4432 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <material name="grey">
    <color rgba="0.6 0.6 0.65 1.0"/>
  </material>
  <material name="orange">
    <color rgba="0.9 0.5 0.1 1.0"/>
  </material>
</robot>
