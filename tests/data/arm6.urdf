<?xml version="1.0"?>
<!-- A small 6R arm written for qprr's tests (not a real product): an elbow offset so that the
     zero configuration is not singular, a spherical wrist, a fixed tool0 flange link, and
     URDF effort/velocity limits. -->
<robot name="arm6">
  <link name="base_link">
    <inertial><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.05"/><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.2"/><mass value="3.0"/><inertia ixx="0.045" iyy="0.045" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.17 0 0"/><mass value="2.0"/><inertia ixx="0.003" iyy="0.022" izz="0.022" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link4">
    <inertial><origin xyz="0.04 0 0"/><mass value="0.8"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link5">
    <inertial><origin xyz="0.03 0 0"/><mass value="0.6"/><inertia ixx="0.0008" iyy="0.0008" izz="0.0008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link6">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.3"/><inertia ixx="0.0003" iyy="0.0003" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tool0"/>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="80" velocity="2.0"/>
  </joint>
  <joint name="shoulder_lift" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="80" velocity="2.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="40" velocity="2.5"/>
  </joint>
  <joint name="wrist_1" type="revolute">
    <parent link="link3"/><child link="link4"/><origin xyz="0.35 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" effort="12" velocity="3.0"/>
  </joint>
  <joint name="wrist_2" type="revolute">
    <parent link="link4"/><child link="link5"/><origin xyz="0.08 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="12" velocity="3.0"/>
  </joint>
  <joint name="wrist_3" type="continuous">
    <parent link="link5"/><child link="link6"/><origin xyz="0.06 0 0"/><axis xyz="0 0 1"/>
    <limit effort="12" velocity="3.0"/>
  </joint>
  <joint name="flange" type="fixed">
    <parent link="link6"/><child link="tool0"/><origin xyz="0.05 0 0"/>
  </joint>
</robot>
