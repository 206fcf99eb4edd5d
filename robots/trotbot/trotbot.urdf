<?xml version="1.0"?>
<!-- trotbot: the trot project's own quadruped, a 5 kg hobby-sized robot. A 0.32 x 0.16 x 0.06 m
     torso and four legs of two 0.12 m segments (hip and knee pitch joints), primitive collision
     shapes. Z up, forward +X. Licensed MIT OR Apache-2.0 with the rest of the project. -->
<robot name="trotbot">
  <link name="torso">
    <inertial><origin xyz="0 0 0"/><mass value="3.0"/>
      <inertia ixx="0.0073" iyy="0.0265" izz="0.032" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><box size="0.32 0.16 0.06"/></geometry></visual>
    <collision><geometry><box size="0.32 0.16 0.06"/></geometry></collision>
  </link>
  <link name="fl_thigh">
    <inertial><origin xyz="0 0 -0.06"/><mass value="0.3"/>
      <inertia ixx="0.000390" iyy="0.000390" izz="0.000060" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></collision>
  </link>
  <link name="fl_shin">
    <inertial><origin xyz="0 0 -0.068"/><mass value="0.2"/>
      <inertia ixx="0.000251" iyy="0.000251" izz="0.000022" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></collision>
    <visual><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="fl_hip" type="revolute">
    <origin xyz="0.16 0.08 -0.02" rpy="0.45 0 0"/><parent link="torso"/><child link="fl_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="20" velocity="12"/>
  </joint>
  <joint name="fl_knee" type="revolute">
    <origin xyz="0 0 -0.12"/><parent link="fl_thigh"/><child link="fl_shin"/>
    <axis xyz="0 1 0"/><limit lower="-0.3" upper="1.8" effort="20" velocity="12"/>
  </joint>
  <link name="fr_thigh">
    <inertial><origin xyz="0 0 -0.06"/><mass value="0.3"/>
      <inertia ixx="0.000390" iyy="0.000390" izz="0.000060" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></collision>
  </link>
  <link name="fr_shin">
    <inertial><origin xyz="0 0 -0.068"/><mass value="0.2"/>
      <inertia ixx="0.000251" iyy="0.000251" izz="0.000022" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></collision>
    <visual><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="fr_hip" type="revolute">
    <origin xyz="0.16 -0.08 -0.02" rpy="-0.45 0 0"/><parent link="torso"/><child link="fr_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="20" velocity="12"/>
  </joint>
  <joint name="fr_knee" type="revolute">
    <origin xyz="0 0 -0.12"/><parent link="fr_thigh"/><child link="fr_shin"/>
    <axis xyz="0 1 0"/><limit lower="-0.3" upper="1.8" effort="20" velocity="12"/>
  </joint>
  <link name="bl_thigh">
    <inertial><origin xyz="0 0 -0.06"/><mass value="0.3"/>
      <inertia ixx="0.000390" iyy="0.000390" izz="0.000060" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></collision>
  </link>
  <link name="bl_shin">
    <inertial><origin xyz="0 0 -0.068"/><mass value="0.2"/>
      <inertia ixx="0.000251" iyy="0.000251" izz="0.000022" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></collision>
    <visual><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="bl_hip" type="revolute">
    <origin xyz="-0.16 0.08 -0.02" rpy="0.45 0 0"/><parent link="torso"/><child link="bl_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="20" velocity="12"/>
  </joint>
  <joint name="bl_knee" type="revolute">
    <origin xyz="0 0 -0.12"/><parent link="bl_thigh"/><child link="bl_shin"/>
    <axis xyz="0 1 0"/><limit lower="-0.3" upper="1.8" effort="20" velocity="12"/>
  </joint>
  <link name="br_thigh">
    <inertial><origin xyz="0 0 -0.06"/><mass value="0.3"/>
      <inertia ixx="0.000390" iyy="0.000390" izz="0.000060" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.06"/><geometry><capsule radius="0.02" length="0.080"/></geometry></collision>
  </link>
  <link name="br_shin">
    <inertial><origin xyz="0 0 -0.068"/><mass value="0.2"/>
      <inertia ixx="0.000251" iyy="0.000251" izz="0.000022" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></visual>
    <collision><origin xyz="0 0 -0.055"/><geometry><capsule radius="0.015" length="0.080"/></geometry></collision>
    <visual><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></visual>
    <collision><origin xyz="0 0 -0.12"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="br_hip" type="revolute">
    <origin xyz="-0.16 -0.08 -0.02" rpy="-0.45 0 0"/><parent link="torso"/><child link="br_thigh"/>
    <axis xyz="0 1 0"/><limit lower="-1.2" upper="1.2" effort="20" velocity="12"/>
  </joint>
  <joint name="br_knee" type="revolute">
    <origin xyz="0 0 -0.12"/><parent link="br_thigh"/><child link="br_shin"/>
    <axis xyz="0 1 0"/><limit lower="-0.3" upper="1.8" effort="20" velocity="12"/>
  </joint>
</robot>
