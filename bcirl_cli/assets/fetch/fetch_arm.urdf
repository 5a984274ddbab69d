<?xml version="1.0"?>
<!--
  Fetch mobile manipulator: base, torso lift and the 7-joint arm, with primitive shapes.

  Written for bcirl (see README.md in this folder). Only the kinematic data of the real robot are
  taken from the public Fetch robot description (fetch_ros/fetch_description, robots/fetch.urdf):
  joint placements (origin xyz/rpy), axes, position limits, velocity and effort limits, and link
  masses. Shapes and inertia tensors are rough primitives made up here; wheels, head, bellows,
  sensors and the finger joints are left out (the fingers are fixed boxes). `ee_link` is the
  end-effector point used by the reach task: 0.08 m ahead of `gripper_link`, between the pads.
-->
<robot name="fetch_arm">
  <material name="grey"><color rgba="0.36 0.36 0.38 1"/></material>
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="blue"><color rgba="0.09 0.51 0.77 1"/></material>

  <link name="base_link">
    <inertial><mass value="70.13"/><inertia ixx="1.2" ixy="0" ixz="0" iyy="1.2" iyz="0" izz="1.0"/></inertial>
    <visual><origin xyz="0 0 0.18"/><geometry><cylinder radius="0.28" length="0.34"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.18"/><geometry><cylinder radius="0.28" length="0.34"/></geometry></collision>
  </link>

  <link name="torso_lift_link">
    <inertial><origin xyz="0 0 0.29"/><mass value="10.78"/><inertia ixx="0.34" ixy="0" ixz="0" iyy="0.34" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="-0.02 0 0.33"/><geometry><box size="0.22 0.3 0.66"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.14 0 0.66"/><geometry><box size="0.16 0.24 0.12"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.02 0 0.33"/><geometry><box size="0.22 0.3 0.66"/></geometry></collision>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <origin xyz="-0.086875 0 0.37743" rpy="0 0 0"/>
    <parent link="base_link"/><child link="torso_lift_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.38615" effort="450.0" velocity="0.1"/>
  </joint>

  <link name="shoulder_pan_link">
    <inertial><origin xyz="0.09 0 0.06"/><mass value="2.56"/><inertia ixx="0.005" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.009"/></inertial>
    <visual><origin xyz="0.06 0 0.03"/><geometry><box size="0.17 0.12 0.12"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.06 0 0.03"/><geometry><box size="0.17 0.12 0.12"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0.119525 0 0.34858" rpy="0 0 0"/>
    <parent link="torso_lift_link"/><child link="shoulder_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6056" upper="1.6056" effort="33.82" velocity="1.256"/>
  </joint>

  <link name="shoulder_lift_link">
    <inertial><origin xyz="0.14 0 0"/><mass value="2.66"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.011"/></inertial>
    <visual><origin xyz="0.11 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.055" length="0.22"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.11 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.055" length="0.22"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0.117 0 0.06" rpy="0 0 0"/>
    <parent link="shoulder_pan_link"/><child link="shoulder_lift_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.221" upper="1.518" effort="131.76" velocity="1.454"/>
  </joint>

  <link name="upperarm_roll_link">
    <inertial><origin xyz="0.07 0 0"/><mass value="2.33"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial>
    <visual><origin xyz="0.0665 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.133"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.0665 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.133"/></geometry></collision>
  </link>
  <joint name="upperarm_roll_joint" type="continuous">
    <origin xyz="0.219 0 0" rpy="0 0 0"/>
    <parent link="shoulder_lift_link"/><child link="upperarm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" velocity="1.571"/>
  </joint>

  <link name="elbow_flex_link">
    <inertial><origin xyz="0.1 0 0"/><mass value="2.13"/><inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial>
    <visual><origin xyz="0.0985 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.197"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.0985 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.05" length="0.197"/></geometry></collision>
  </link>
  <joint name="elbow_flex_joint" type="revolute">
    <origin xyz="0.133 0 0" rpy="0 0 0"/>
    <parent link="upperarm_roll_link"/><child link="elbow_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.251" upper="2.251" effort="66.18" velocity="1.521"/>
  </joint>

  <link name="forearm_roll_link">
    <inertial><origin xyz="0.06 0 0"/><mass value="1.66"/><inertia ixx="0.0016" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0035"/></inertial>
    <visual><origin xyz="0.06225 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.1245"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.06225 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.1245"/></geometry></collision>
  </link>
  <joint name="forearm_roll_joint" type="continuous">
    <origin xyz="0.197 0 0" rpy="0 0 0"/>
    <parent link="elbow_flex_link"/><child link="forearm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" velocity="1.571"/>
  </joint>

  <link name="wrist_flex_link">
    <inertial><origin xyz="0.07 0 0"/><mass value="1.73"/><inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0042" iyz="0" izz="0.0042"/></inertial>
    <visual><origin xyz="0.06925 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.1385"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.06925 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.045" length="0.1385"/></geometry></collision>
  </link>
  <joint name="wrist_flex_joint" type="revolute">
    <origin xyz="0.1245 0 0" rpy="0 0 0"/>
    <parent link="forearm_roll_link"/><child link="wrist_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.16" upper="2.16" effort="25.7" velocity="2.268"/>
  </joint>

  <link name="wrist_roll_link">
    <inertial><origin xyz="0.01 0 0"/><mass value="0.14"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0.03 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.06"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.03 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.04" length="0.06"/></geometry></collision>
  </link>
  <joint name="wrist_roll_joint" type="continuous">
    <origin xyz="0.1385 0 0" rpy="0 0 0"/>
    <parent link="wrist_flex_link"/><child link="wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" velocity="2.268"/>
  </joint>

  <link name="gripper_link">
    <inertial><origin xyz="-0.09 0 0"/><mass value="1.52"/><inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0019" iyz="0" izz="0.0024"/></inertial>
    <visual><origin xyz="-0.05 0 0"/><geometry><box size="0.1 0.13 0.07"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0.045 0.045 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0.045 -0.045 0"/><geometry><box size="0.09 0.015 0.03"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.05 0 0"/><geometry><box size="0.1 0.13 0.07"/></geometry></collision>
  </link>
  <joint name="gripper_axis" type="fixed">
    <origin xyz="0.16645 0 0" rpy="0 0 0"/>
    <parent link="wrist_roll_link"/><child link="gripper_link"/>
  </joint>

  <link name="ee_link">
    <inertial><mass value="0.001"/><inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
  <joint name="ee_joint" type="fixed">
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
    <parent link="gripper_link"/><child link="ee_link"/>
  </joint>
</robot>
