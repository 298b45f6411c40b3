<?xml version="1.0"?>
<!-- Baxter research robot: kinematics, limits and inertias of RethinkRobotics
     baxter_description (BSD licence, see NOTICE); primitive geometry after its
     collision shapes. Link frames coincide with the real URDF's link frames. -->
<robot name="baxter" xmlns:drake="http://drake.mit.edu">
  <material name="baxter_dark"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="baxter_grey"><color rgba="0.35 0.35 0.35 1"/></material>
  <material name="baxter_red"><color rgba="0.5 0.1 0.1 1"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="35.336455"/>
      <inertia ixx="1.849155" ixy="-0.000354" ixz="-0.154188" iyy="1.662671" iyz="0.003292" izz="0.802239"/>
    </inertial>
    <visual name="torso_visual_0">
      <origin xyz="-0.06 0 0.31" rpy="0 0 0"/>
      <geometry><box size="0.26 0.30 0.62"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="torso_collision_0">
      <origin xyz="-0.06 0 0.31" rpy="0 0 0"/>
      <geometry><box size="0.26 0.30 0.62"/></geometry>
    </collision>
    <visual name="torso_visual_1">
      <origin xyz="0.06 0 0.817" rpy="0 0 0"/>
      <geometry><cylinder radius="0.085" length="0.01"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="torso_collision_1">
      <origin xyz="0.06 0 0.817" rpy="0 0 0"/>
      <geometry><cylinder radius="0.085" length="0.01"/></geometry>
    </collision>
  </link>
  <joint name="torso_t0" type="fixed">
    <parent link="base"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="pedestal">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="60.86397744"/>
      <inertia ixx="5.0635929" ixy="0.00103417" ixz="0.80199628" iyy="6.08689388" iyz="0.00105311" izz="4.96191932"/>
    </inertial>
    <visual name="pedestal_visual_0">
      <origin xyz="-0.04 0 -0.775" rpy="0 0 0"/>
      <geometry><box size="0.92 0.83 0.3"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="pedestal_collision_0">
      <origin xyz="-0.04 0 -0.775" rpy="0 0 0"/>
      <geometry><box size="0.92 0.83 0.3"/></geometry>
    </collision>
    <visual name="pedestal_visual_1">
      <origin xyz="-0.04 0 -0.35" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.55"/></geometry>
      <material name="baxter_grey"/>
    </visual>
    <collision name="pedestal_collision_1">
      <origin xyz="-0.04 0 -0.35" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.55"/></geometry>
    </collision>
  </link>
  <joint name="pedestal_fixed" type="fixed">
    <parent link="torso"/>
    <child link="pedestal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.547767"/>
      <inertia ixx="0.004641" ixy="0.000159" ixz="0.000242" iyy="0.003295" iyz="-0.001324" izz="0.003415"/>
    </inertial>
    <visual name="head_visual_0">
      <origin xyz="-0.0347 0 0.00953" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="head_collision_0">
      <origin xyz="-0.0347 0 0.00953" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="head_pan" type="revolute">
    <parent link="torso"/>
    <child link="head"/>
    <origin xyz="0.0947 0 0.686" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="1.57079632679" velocity="10000" effort="50000"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="head_pan_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="head_pan"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="head_pan_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="screen">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.440171"/>
      <inertia ixx="0.004006" ixy="0.00023" ixz="2e-06" iyy="0.0028" iyz="2.9e-05" izz="0.001509"/>
    </inertial>
    <visual name="screen_visual_0">
      <origin xyz="0 -0.016 0" rpy="0.261666667 0 0"/>
      <geometry><box size="0.218 0.16 0.01"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="screen_collision_0">
      <origin xyz="0 -0.016 0" rpy="0.261666667 0 0"/>
      <geometry><box size="0.218 0.16 0.01"/></geometry>
    </collision>
  </link>
  <joint name="head_nod" type="fixed">
    <parent link="head"/>
    <child link="screen"/>
    <origin xyz="0.088 0 0" rpy="1.9198622 0 1.57079632679"/>
  </joint>
  <link name="head_camera">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
  </link>
  <joint name="head_camera" type="fixed">
    <parent link="head"/>
    <child link="head_camera"/>
    <origin xyz="0.12839 0 0.06368" rpy="1.9198622 0 1.57079632679"/>
  </joint>
  <link name="right_arm_mount">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
  </link>
  <joint name="right_torso_arm_mount" type="fixed">
    <parent link="torso"/>
    <child link="right_arm_mount"/>
    <origin xyz="0.024645 -0.219645 0.118588" rpy="0 0 -0.7854"/>
  </joint>
  <link name="right_upper_shoulder">
    <inertial>
      <origin xyz="0.01783 0.00086 0.19127" rpy="0 0 0"/>
      <mass value="5.70044"/>
      <inertia ixx="0.04709102262" ixy="0.00012787556" ixz="0.00614870039" iyy="0.03766976455" iyz="0.00078086899" izz="0.03595988478"/>
    </inertial>
    <visual name="right_upper_shoulder_visual_0">
      <origin xyz="0 0 0.1361" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2722"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_upper_shoulder_collision_0">
      <origin xyz="0 0 0.1361" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2722"/></geometry>
    </collision>
  </link>
  <joint name="right_s0" type="revolute">
    <parent link="right_arm_mount"/>
    <child link="right_upper_shoulder"/>
    <origin xyz="0.055695 0 0.011038" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.70167993878" upper="1.70167993878" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_s0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_s0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_s0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_lower_shoulder">
    <inertial>
      <origin xyz="0.06845 0.00269 -0.00529" rpy="0 0 0"/>
      <mass value="3.22698"/>
      <inertia ixx="0.01175209419" ixy="-0.00030096398" ixz="0.00207675762" iyy="0.0278859752" iyz="-0.00018821993" izz="0.02078749298"/>
    </inertial>
    <visual name="right_lower_shoulder_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_lower_shoulder_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="right_s1" type="revolute">
    <parent link="right_upper_shoulder"/>
    <child link="right_lower_shoulder"/>
    <origin xyz="0.069 0 0.27035" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.147" upper="1.047" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_s1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_s1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_s1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_upper_elbow">
    <inertial>
      <origin xyz="-0.00276 0.00132 0.18086" rpy="0 0 0"/>
      <mass value="4.31272"/>
      <inertia ixx="0.02661733557" ixy="0.00029270634" ixz="0.00392189887" iyy="0.02844355207" iyz="0.0010838933" izz="0.01248008322"/>
    </inertial>
    <visual name="right_upper_elbow_visual_0">
      <origin xyz="0 0 -0.0535" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.107"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_upper_elbow_collision_0">
      <origin xyz="0 0 -0.0535" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.107"/></geometry>
    </collision>
    <visual name="right_upper_elbow_visual_1">
      <origin xyz="0 0 0.1415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.273"/></geometry>
      <material name="baxter_grey"/>
    </visual>
    <collision name="right_upper_elbow_collision_1">
      <origin xyz="0 0 0.1415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.273"/></geometry>
    </collision>
  </link>
  <joint name="right_e0" type="revolute">
    <parent link="right_lower_shoulder"/>
    <child link="right_upper_elbow"/>
    <origin xyz="0.102 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05417993878" upper="3.05417993878" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_e0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_e0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_e0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_lower_elbow">
    <inertial>
      <origin xyz="0.02611 0.00159 -0.01117" rpy="0 0 0"/>
      <mass value="2.07206"/>
      <inertia ixx="0.00711582686" ixy="0.00036036173" ixz="0.0007459496" iyy="0.01318227876" iyz="-0.00019663418" izz="0.00926852064"/>
    </inertial>
    <visual name="right_lower_elbow_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_lower_elbow_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
  </link>
  <joint name="right_e1" type="revolute">
    <parent link="right_upper_elbow"/>
    <child link="right_lower_elbow"/>
    <origin xyz="0.069 0 0.26242" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="2.618" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_e1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_e1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_e1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_upper_forearm">
    <inertial>
      <origin xyz="-0.00168 0.0046 0.13952" rpy="0 0 0"/>
      <mass value="2.24665"/>
      <inertia ixx="0.01667742825" ixy="0.00018403705" ixz="0.00018657629" iyy="0.01675457264" iyz="-0.00064732352" izz="0.0037463115"/>
    </inertial>
    <visual name="right_upper_forearm_visual_0">
      <origin xyz="0 0 -0.044" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.088"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_upper_forearm_collision_0">
      <origin xyz="0 0 -0.044" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.088"/></geometry>
    </collision>
    <visual name="right_upper_forearm_visual_1">
      <origin xyz="0 0 0.12041" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.272"/></geometry>
      <material name="baxter_grey"/>
    </visual>
    <collision name="right_upper_forearm_collision_1">
      <origin xyz="0 0 0.12041" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.272"/></geometry>
    </collision>
  </link>
  <joint name="right_w0" type="revolute">
    <parent link="right_lower_elbow"/>
    <child link="right_upper_forearm"/>
    <origin xyz="0.10359 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_w0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_w0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_w0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_lower_forearm">
    <inertial>
      <origin xyz="0.06041 0.00697 0.006" rpy="0 0 0"/>
      <mass value="1.60979"/>
      <inertia ixx="0.00387607152" ixy="-0.00044384784" ixz="-0.00021115038" iyy="0.00700537914" iyz="0.00015348067" izz="0.0055275524"/>
    </inertial>
    <visual name="right_lower_forearm_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_lower_forearm_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
  </link>
  <joint name="right_w1" type="revolute">
    <parent link="right_upper_forearm"/>
    <child link="right_lower_forearm"/>
    <origin xyz="0.01 0 0.2707" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="2.094" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_w1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_w1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_w1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_wrist">
    <inertial>
      <origin xyz="0.00198 0.00125 0.01855" rpy="0 0 0"/>
      <mass value="0.35093"/>
      <inertia ixx="0.00025289155" ixy="5.75311e-06" ixz="-1.59345e-06" iyy="0.0002688601" iyz="-5.19818e-06" izz="0.0003074118"/>
    </inertial>
    <visual name="right_wrist_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.165"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="right_wrist_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.165"/></geometry>
    </collision>
  </link>
  <joint name="right_w2" type="revolute">
    <parent link="right_lower_forearm"/>
    <child link="right_wrist"/>
    <origin xyz="0.115975 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="right_w2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_w2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_w2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_hand">
    <inertial>
      <origin xyz="0.01093 0.00042 -0.01532" rpy="0 0 0"/>
      <mass value="0.19125"/>
      <inertia ixx="0.00017588" ixy="1.47073e-06" ixz="2.43633e-05" iyy="0.00021166377" iyz="1.72689e-06" izz="0.00023745397"/>
    </inertial>
    <visual name="right_hand_visual_0">
      <origin xyz="0 0 -0.0232" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0464"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="right_hand_collision_0">
      <origin xyz="0 0 -0.0232" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0464"/></geometry>
    </collision>
  </link>
  <joint name="right_hand" type="fixed">
    <parent link="right_wrist"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.11355" rpy="0 0 0"/>
  </joint>
  <link name="right_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
    <visual name="right_gripper_visual_0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.025 0.075 0.035"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="right_gripper_collision_0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.025 0.075 0.035"/></geometry>
    </collision>
  </link>
  <joint name="right_endpoint" type="fixed">
    <parent link="right_hand"/>
    <child link="right_gripper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <link name="left_arm_mount">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
  </link>
  <joint name="left_torso_arm_mount" type="fixed">
    <parent link="torso"/>
    <child link="left_arm_mount"/>
    <origin xyz="0.024645 0.219645 0.118588" rpy="0 0 0.7854"/>
  </joint>
  <link name="left_upper_shoulder">
    <inertial>
      <origin xyz="0.01783 0.00086 0.19127" rpy="0 0 0"/>
      <mass value="5.70044"/>
      <inertia ixx="0.04709102262" ixy="0.00012787556" ixz="0.00614870039" iyy="0.03766976455" iyz="0.00078086899" izz="0.03595988478"/>
    </inertial>
    <visual name="left_upper_shoulder_visual_0">
      <origin xyz="0 0 0.1361" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2722"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_upper_shoulder_collision_0">
      <origin xyz="0 0 0.1361" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2722"/></geometry>
    </collision>
  </link>
  <joint name="left_s0" type="revolute">
    <parent link="left_arm_mount"/>
    <child link="left_upper_shoulder"/>
    <origin xyz="0.055695 0 0.011038" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.70167993878" upper="1.70167993878" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_s0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_s0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_s0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_lower_shoulder">
    <inertial>
      <origin xyz="0.06845 0.00269 -0.00529" rpy="0 0 0"/>
      <mass value="3.22698"/>
      <inertia ixx="0.01175209419" ixy="-0.00030096398" ixz="0.00207675762" iyy="0.0278859752" iyz="-0.00018821993" izz="0.02078749298"/>
    </inertial>
    <visual name="left_lower_shoulder_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_lower_shoulder_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="left_s1" type="revolute">
    <parent link="left_upper_shoulder"/>
    <child link="left_lower_shoulder"/>
    <origin xyz="0.069 0 0.27035" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.147" upper="1.047" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_s1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_s1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_s1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_upper_elbow">
    <inertial>
      <origin xyz="-0.00276 0.00132 0.18086" rpy="0 0 0"/>
      <mass value="4.31272"/>
      <inertia ixx="0.02661733557" ixy="0.00029270634" ixz="0.00392189887" iyy="0.02844355207" iyz="0.0010838933" izz="0.01248008322"/>
    </inertial>
    <visual name="left_upper_elbow_visual_0">
      <origin xyz="0 0 -0.0535" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.107"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_upper_elbow_collision_0">
      <origin xyz="0 0 -0.0535" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.107"/></geometry>
    </collision>
    <visual name="left_upper_elbow_visual_1">
      <origin xyz="0 0 0.1415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.273"/></geometry>
      <material name="baxter_grey"/>
    </visual>
    <collision name="left_upper_elbow_collision_1">
      <origin xyz="0 0 0.1415" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.273"/></geometry>
    </collision>
  </link>
  <joint name="left_e0" type="revolute">
    <parent link="left_lower_shoulder"/>
    <child link="left_upper_elbow"/>
    <origin xyz="0.102 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05417993878" upper="3.05417993878" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_e0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_e0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_e0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_lower_elbow">
    <inertial>
      <origin xyz="0.02611 0.00159 -0.01117" rpy="0 0 0"/>
      <mass value="2.07206"/>
      <inertia ixx="0.00711582686" ixy="0.00036036173" ixz="0.0007459496" iyy="0.01318227876" iyz="-0.00019663418" izz="0.00926852064"/>
    </inertial>
    <visual name="left_lower_elbow_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_lower_elbow_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
  </link>
  <joint name="left_e1" type="revolute">
    <parent link="left_upper_elbow"/>
    <child link="left_lower_elbow"/>
    <origin xyz="0.069 0 0.26242" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.05" upper="2.618" velocity="2.5" effort="60.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_e1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_e1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_e1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_upper_forearm">
    <inertial>
      <origin xyz="-0.00168 0.0046 0.13952" rpy="0 0 0"/>
      <mass value="2.24665"/>
      <inertia ixx="0.01667742825" ixy="0.00018403705" ixz="0.00018657629" iyy="0.01675457264" iyz="-0.00064732352" izz="0.0037463115"/>
    </inertial>
    <visual name="left_upper_forearm_visual_0">
      <origin xyz="0 0 -0.044" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.088"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_upper_forearm_collision_0">
      <origin xyz="0 0 -0.044" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.088"/></geometry>
    </collision>
    <visual name="left_upper_forearm_visual_1">
      <origin xyz="0 0 0.12041" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.272"/></geometry>
      <material name="baxter_grey"/>
    </visual>
    <collision name="left_upper_forearm_collision_1">
      <origin xyz="0 0 0.12041" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.272"/></geometry>
    </collision>
  </link>
  <joint name="left_w0" type="revolute">
    <parent link="left_lower_elbow"/>
    <child link="left_upper_forearm"/>
    <origin xyz="0.10359 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_w0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_w0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_w0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_lower_forearm">
    <inertial>
      <origin xyz="0.06041 0.00697 0.006" rpy="0 0 0"/>
      <mass value="1.60979"/>
      <inertia ixx="0.00387607152" ixy="-0.00044384784" ixz="-0.00021115038" iyy="0.00700537914" iyz="0.00015348067" izz="0.0055275524"/>
    </inertial>
    <visual name="left_lower_forearm_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_lower_forearm_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.10"/></geometry>
    </collision>
  </link>
  <joint name="left_w1" type="revolute">
    <parent link="left_upper_forearm"/>
    <child link="left_lower_forearm"/>
    <origin xyz="0.01 0 0.2707" rpy="-1.57079632679 -1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079632679" upper="2.094" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_w1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_w1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_w1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_wrist">
    <inertial>
      <origin xyz="0.00198 0.00125 0.01855" rpy="0 0 0"/>
      <mass value="0.35093"/>
      <inertia ixx="0.00025289155" ixy="5.75311e-06" ixz="-1.59345e-06" iyy="0.0002688601" iyz="-5.19818e-06" izz="0.0003074118"/>
    </inertial>
    <visual name="left_wrist_visual_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.165"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="left_wrist_collision_0">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.165"/></geometry>
    </collision>
  </link>
  <joint name="left_w2" type="revolute">
    <parent link="left_lower_forearm"/>
    <child link="left_wrist"/>
    <origin xyz="0.115975 0 0" rpy="1.57079632679 0 1.57079632679"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.059" upper="3.059" velocity="5.0" effort="20.0"/>
    <dynamics damping="0.7"/>
  </joint>
  <transmission name="left_w2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_w2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_w2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="left_hand">
    <inertial>
      <origin xyz="0.01093 0.00042 -0.01532" rpy="0 0 0"/>
      <mass value="0.19125"/>
      <inertia ixx="0.00017588" ixy="1.47073e-06" ixz="2.43633e-05" iyy="0.00021166377" iyz="1.72689e-06" izz="0.00023745397"/>
    </inertial>
    <visual name="left_hand_visual_0">
      <origin xyz="0 0 -0.0232" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0464"/></geometry>
      <material name="baxter_dark"/>
    </visual>
    <collision name="left_hand_collision_0">
      <origin xyz="0 0 -0.0232" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0464"/></geometry>
    </collision>
  </link>
  <joint name="left_hand" type="fixed">
    <parent link="left_wrist"/>
    <child link="left_hand"/>
    <origin xyz="0 0 0.11355" rpy="0 0 0"/>
  </joint>
  <link name="left_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.00094542"/>
      <inertia ixx="2e-08" ixy="0" ixz="0" iyy="3e-08" iyz="0" izz="2e-08"/>
    </inertial>
    <visual name="left_gripper_visual_0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.025 0.075 0.035"/></geometry>
      <material name="baxter_red"/>
    </visual>
    <collision name="left_gripper_collision_0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.025 0.075 0.035"/></geometry>
    </collision>
  </link>
  <joint name="left_endpoint" type="fixed">
    <parent link="left_hand"/>
    <child link="left_gripper"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
  <drake:collision_filter_group name="baxter_self">
    <drake:member link="base"/>
    <drake:member link="torso"/>
    <drake:member link="pedestal"/>
    <drake:member link="head"/>
    <drake:member link="screen"/>
    <drake:member link="head_camera"/>
    <drake:member link="right_arm_mount"/>
    <drake:member link="right_upper_shoulder"/>
    <drake:member link="right_lower_shoulder"/>
    <drake:member link="right_upper_elbow"/>
    <drake:member link="right_lower_elbow"/>
    <drake:member link="right_upper_forearm"/>
    <drake:member link="right_lower_forearm"/>
    <drake:member link="right_wrist"/>
    <drake:member link="right_hand"/>
    <drake:member link="right_gripper"/>
    <drake:member link="left_arm_mount"/>
    <drake:member link="left_upper_shoulder"/>
    <drake:member link="left_lower_shoulder"/>
    <drake:member link="left_upper_elbow"/>
    <drake:member link="left_lower_elbow"/>
    <drake:member link="left_upper_forearm"/>
    <drake:member link="left_lower_forearm"/>
    <drake:member link="left_wrist"/>
    <drake:member link="left_hand"/>
    <drake:member link="left_gripper"/>
    <drake:ignored_collision_filter_group name="baxter_self"/>
  </drake:collision_filter_group>
</robot>
