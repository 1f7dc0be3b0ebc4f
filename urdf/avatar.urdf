<?xml version="1.0"?>
<!-- gesture_synth avatar: an upper body (torso, head, two arms) for RViz.
     Frames follow REP 103 (x forward, y left, z up). At zero every joint angle the arms hang
     down by the sides with the palms facing the thighs. Each arm has a 3-DoF shoulder
     (pitch about y, then roll about x, then yaw about the upper arm), an elbow and a
     forearm roll; axes are mirrored on the right so that a positive angle means the same
     motion on both sides: pitch + = raise forward (flexion), roll + = raise sideways
     (abduction), yaw + = internal rotation, elbow + = flexion, forearm roll + = pronation.
     Limits are a healthy adult's active range of motion [rad] and a brisk gesturing
     speed [rad/s]. Lengths are of a 1.75 m adult [m]. -->
<robot name="gesture_synth_avatar">
  <material name="skin"><color rgba="0.87 0.72 0.60 1"/></material>
  <material name="shirt"><color rgba="0.20 0.35 0.60 1"/></material>
  <material name="sleeve"><color rgba="0.25 0.42 0.70 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.18 1"/></material>
  <link name="base_link"/>
  <link name="torso">
    <visual><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><box size="0.20 0.34 0.50"/></geometry><material name="shirt"/></visual>
    <collision><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><box size="0.20 0.34 0.50"/></geometry></collision>
    <inertial><mass value="20.0"/><origin xyz="0 0 0"/><inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial>
  </link>
  <joint name="torso_joint" type="fixed">
    <parent link="base_link"/><child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="neck">
    <visual><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.04" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.08"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0 0 0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="neck_joint" type="fixed">
    <parent link="torso"/><child link="neck"/>
    <origin xyz="0 0 0.50" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <visual><origin xyz="0 0 0.10" rpy="0 0 0"/><geometry><sphere radius="0.105"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0.10" rpy="0 0 0"/><geometry><sphere radius="0.105"/></geometry></collision>
    <inertial><mass value="4.5"/><origin xyz="0 0 0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="head_joint" type="fixed">
    <parent link="neck"/><child link="head"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
  </joint>
  <link name="left_shoulder">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="sleeve"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <inertial><mass value="0.5"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="left_shoulder_mount" type="fixed">
    <parent link="torso"/><child link="left_shoulder"/>
    <origin xyz="0 0.20 0.44" rpy="0 0 0"/>
  </joint>
  <link name="left_shoulder_pitch_link"/>
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="left_shoulder"/><child link="left_shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="3.0" effort="30" velocity="3.0"/>
  </joint>
  <link name="left_shoulder_roll_link"/>
  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_shoulder_pitch_link"/><child link="left_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="2.8" effort="30" velocity="3.0"/>
  </joint>
  <link name="left_upper_arm">
    <visual><origin xyz="0 0 -0.145" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.29"/></geometry><material name="sleeve"/></visual>
    <collision><origin xyz="0 0 -0.145" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.29"/></geometry></collision>
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="left_shoulder_yaw" type="revolute">
    <parent link="left_shoulder_roll_link"/><child link="left_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.4" upper="1.2" effort="30" velocity="3.5"/>
  </joint>
  <link name="left_elbow_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.042"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.042"/></geometry></collision>
    <inertial><mass value="0.2"/><origin xyz="0 0 0"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm"/><child link="left_elbow_link"/>
    <origin xyz="0 0 -0.29" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.5" effort="30" velocity="4.0"/>
  </joint>
  <link name="left_forearm">
    <visual><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.26"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.26"/></geometry></collision>
    <inertial><mass value="1.2"/><origin xyz="0 0 0"/><inertia ixx="0.007" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.007"/></inertial>
  </link>
  <joint name="left_forearm_roll" type="revolute">
    <parent link="left_elbow_link"/><child link="left_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.4" upper="1.4" effort="30" velocity="5.0"/>
  </joint>
  <link name="left_hand">
    <visual><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><box size="0.08 0.03 0.18"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><box size="0.08 0.03 0.18"/></geometry></collision>
    <inertial><mass value="0.4"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="left_wrist" type="fixed">
    <parent link="left_forearm"/><child link="left_hand"/>
    <origin xyz="0 0 -0.26" rpy="0 0 0"/>
  </joint>
  <link name="right_shoulder">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry><material name="sleeve"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <inertial><mass value="0.5"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="right_shoulder_mount" type="fixed">
    <parent link="torso"/><child link="right_shoulder"/>
    <origin xyz="0 -0.20 0.44" rpy="0 0 0"/>
  </joint>
  <link name="right_shoulder_pitch_link"/>
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="right_shoulder"/><child link="right_shoulder_pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.9" upper="3.0" effort="30" velocity="3.0"/>
  </joint>
  <link name="right_shoulder_roll_link"/>
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder_pitch_link"/><child link="right_shoulder_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.4" upper="2.8" effort="30" velocity="3.0"/>
  </joint>
  <link name="right_upper_arm">
    <visual><origin xyz="0 0 -0.145" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.29"/></geometry><material name="sleeve"/></visual>
    <collision><origin xyz="0 0 -0.145" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.29"/></geometry></collision>
    <inertial><mass value="2.0"/><origin xyz="0 0 0"/><inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
  </link>
  <joint name="right_shoulder_yaw" type="revolute">
    <parent link="right_shoulder_roll_link"/><child link="right_upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.4" upper="1.2" effort="30" velocity="3.5"/>
  </joint>
  <link name="right_elbow_link">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.042"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.042"/></geometry></collision>
    <inertial><mass value="0.2"/><origin xyz="0 0 0"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/><child link="right_elbow_link"/>
    <origin xyz="0 0 -0.29" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="2.5" effort="30" velocity="4.0"/>
  </joint>
  <link name="right_forearm">
    <visual><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.26"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 -0.13" rpy="0 0 0"/><geometry><cylinder radius="0.035" length="0.26"/></geometry></collision>
    <inertial><mass value="1.2"/><origin xyz="0 0 0"/><inertia ixx="0.007" ixy="0" ixz="0" iyy="0.007" iyz="0" izz="0.007"/></inertial>
  </link>
  <joint name="right_forearm_roll" type="revolute">
    <parent link="right_elbow_link"/><child link="right_forearm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.4" upper="1.4" effort="30" velocity="5.0"/>
  </joint>
  <link name="right_hand">
    <visual><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><box size="0.08 0.03 0.18"/></geometry><material name="skin"/></visual>
    <collision><origin xyz="0 0 -0.09" rpy="0 0 0"/><geometry><box size="0.08 0.03 0.18"/></geometry></collision>
    <inertial><mass value="0.4"/><origin xyz="0 0 0"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="right_wrist" type="fixed">
    <parent link="right_forearm"/><child link="right_hand"/>
    <origin xyz="0 0 -0.26" rpy="0 0 0"/>
  </joint>
</robot>
