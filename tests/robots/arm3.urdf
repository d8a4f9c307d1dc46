<?xml version="1.0"?>
<!-- A 3-joint arm for tests/test_robots.py: revolute, revolute, prismatic; a fixed joint inside
     the chain (link2 -> link2b, merged into link2's body), a fixed sensor off the chain on link1
     (merged), a massless moving branch (dropped) and a massless tool frame. -->
<robot name="arm3">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.01 0.02 0.15" rpy="0.1 -0.2 0.3"/>
      <mass value="2.5"/>
      <inertia ixx="0.03" ixy="0.001" ixz="-0.002" iyy="0.025" iyz="0.0015" izz="0.012"/>
    </inertial>
    <visual><geometry><mesh filename="meshes/link1.stl"/></geometry></visual>
  </link>
  <link name="sensor">
    <inertial>
      <origin xyz="0 0 0.01"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="flag"/>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0.01" rpy="0 0.4 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0.0001" iyy="0.03" iyz="-0.0003" izz="0.029"/>
    </inertial>
  </link>
  <link name="link2b">
    <inertial>
      <origin xyz="0.05 0.01 0" rpy="0.3 0 0.2"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0.0001" iyy="0.002" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.1 0.005 -0.01" rpy="-0.2 0.1 0.5"/>
      <mass value="0.9"/>
      <inertia ixx="0.0008" ixy="0.00005" ixz="0" iyy="0.004" iyz="0.0001" izz="0.0041"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.0" effort="80"/>
  </joint>
  <joint name="sensor_mount" type="fixed">
    <parent link="link1"/><child link="sensor"/>
    <origin xyz="0.05 0 0.2" rpy="0 0 1.0"/>
  </joint>
  <joint name="flag_joint" type="revolute">
    <parent link="link1"/><child link="flag"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="1" effort="1"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.02 0 0.3" rpy="1.5707963267948966 0 0.2"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-1.5" upper="1.8" velocity="2.5" effort="40"/>
  </joint>
  <joint name="link2_extension" type="fixed">
    <parent link="link2"/><child link="link2b"/>
    <origin xyz="0.35 0 0" rpy="0 0.1 0"/>
  </joint>
  <joint name="joint3" type="prismatic">
    <parent link="link2b"/><child link="link3"/>
    <origin xyz="0.05 0 0" rpy="0 0 0.1"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.25" velocity="0.5" effort="100"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/><child link="tool0"/>
    <origin xyz="0.2 0 0"/>
  </joint>
</robot>
