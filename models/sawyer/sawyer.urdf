<?xml version="1.0"?>
<!-- Rethink Robotics Sawyer: kinematics and limits of sawyer_description (Apache-2.0,
     see NOTICE), inertias as robosuite's model of it; primitive geometry after
     robosuite's collision shapes. Link frames coincide with the real URDF's. -->
<robot name="sawyer" xmlns:drake="http://drake.mit.edu">
  <material name="sawyer_dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="sawyer_red"><color rgba="0.55 0.08 0.08 1"/></material>
  <material name="sawyer_grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <link name="right_arm_base_link">
    <inertial>
      <origin xyz="-0.0006241 -2.8025e-05 0.065404" rpy="0 0 0"/>
      <mass value="2.0687"/>
      <inertia ixx="0.00675989755" ixy="-4.2022755e-05" ixz="-6.19723349e-07" iyy="0.00678769689" iyz="1.5887987e-05" izz="0.00740309556"/>
    </inertial>
    <visual name="right_arm_base_link_visual_0">
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.24"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <collision name="right_arm_base_link_collision_0">
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.24"/></geometry>
    </collision>
  </link>
  <joint name="right_arm_base_link_fixed" type="fixed">
    <parent link="base"/>
    <child link="right_arm_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_l0">
    <inertial>
      <origin xyz="0.024366 0.010969 0.14363" rpy="0 0 0"/>
      <mass value="5.3213"/>
      <inertia ixx="0.0533139929" ixy="0.0047092874" ixz="0.0117340416" iyy="0.057902024" iyz="0.00801793054" izz="0.0236589831"/>
    </inertial>
    <visual name="right_l0_visual_0">
      <origin xyz="0.08 0 0.23" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.07 0.07 0.07"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l0_collision_0">
      <origin xyz="0.08 0 0.23" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <visual name="right_l0_visual_1">
      <origin xyz="0.0 0 0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l0_collision_1">
      <origin xyz="0.0 0 0.16" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="right_j0" type="revolute">
    <parent link="right_arm_base_link"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" velocity="1.74" effort="80.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j0_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j0"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j0_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="head">
    <inertial>
      <origin xyz="0.0053207 -2.6549e-05 0.1021" rpy="0 0 0"/>
      <mass value="1.5795"/>
      <inertia ixx="0.0118330387" ixy="-4.46695435e-06" ixz="4.94258735e-05" iyy="0.00827089553" iyz="4.2123923e-07" izz="0.00496609579"/>
    </inertial>
    <visual name="head_visual_0">
      <origin xyz="0.03 0 0.10" rpy="0 0 0"/>
      <geometry><box size="0.06 0.24 0.16"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <collision name="head_collision_0">
      <origin xyz="0.03 0 0.10" rpy="0 0 0"/>
      <geometry><box size="0.06 0.24 0.16"/></geometry>
    </collision>
  </link>
  <joint name="head_fixed" type="fixed">
    <parent link="right_l0"/>
    <child link="head"/>
    <origin xyz="0 0 0.2965" rpy="0 0 0"/>
  </joint>
  <link name="right_l1">
    <inertial>
      <origin xyz="-0.0030849 -0.026811 0.092521" rpy="0 0 0"/>
      <mass value="4.505"/>
      <inertia ixx="0.0223980054" ixy="-0.000239862041" ixz="-0.000293624162" iyy="0.0146129928" iyz="-0.00608750062" izz="0.0172950017"/>
    </inertial>
    <visual name="right_l1_visual_0">
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.07 0.07 0.07"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l1_collision_0">
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <visual name="right_l1_visual_1">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l1_collision_1">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
    </collision>
  </link>
  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081 0.05 0.237" rpy="-1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8095" upper="2.2736" velocity="1.328" effort="80.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j1_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j1_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_l2">
    <inertial>
      <origin xyz="-0.00016044 -0.014967 0.13582" rpy="0 0 0"/>
      <mass value="1.745"/>
      <inertia ixx="0.0255060058" ixy="4.41007035e-06" ixz="1.49521054e-05" iyy="0.0253000393" iyz="-0.00332040567" izz="0.00341790485"/>
    </inertial>
    <visual name="right_l2_visual_0">
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.34"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l2_collision_0">
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.34"/></geometry>
    </collision>
    <visual name="right_l2_visual_1">
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.06 0.06 0.06"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l2_collision_1">
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14 0.1425" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0426" upper="3.0426" velocity="1.957" effort="40.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j2_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j2_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_l3">
    <inertial>
      <origin xyz="-0.0048135 -0.0281 -0.084154" rpy="0 0 0"/>
      <mass value="2.5097"/>
      <inertia ixx="0.0101600156" ixy="-9.74017806e-06" ixz="0.000266245055" iyy="0.00656850315" iyz="0.00303159883" izz="0.00690780121"/>
    </inertial>
    <visual name="right_l3_visual_0">
      <origin xyz="0 -0.01 -0.12" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.06 0.06 0.06"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l3_collision_0">
      <origin xyz="0 -0.01 -0.12" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <visual name="right_l3_visual_1">
      <origin xyz="0 -0.01 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l3_collision_1">
      <origin xyz="0 -0.01 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042 0.26" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0439" upper="3.0439" velocity="1.957" effort="40.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j3_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j3"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j3_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_l4">
    <inertial>
      <origin xyz="-0.0018844 0.0069001 0.1341" rpy="0 0 0"/>
      <mass value="1.1136"/>
      <inertia ixx="0.0135569562" ixy="1.81149096e-05" ixz="0.000135230828" iyy="0.0135549739" iyz="0.00105609763" izz="0.00136579992"/>
    </inertial>
    <visual name="right_l4_visual_0">
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.30"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l4_collision_0">
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.30"/></geometry>
    </collision>
    <visual name="right_l4_visual_1">
      <origin xyz="0 0.01 0.26" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.06 0.06 0.06"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision name="right_l4_collision_1">
      <origin xyz="0 0.01 0.26" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j4_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j4"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j4_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_l5">
    <inertial>
      <origin xyz="0.0061133 -0.023697 0.076416" rpy="0 0 0"/>
      <mass value="1.5625"/>
      <inertia ixx="0.00473279662" ixy="0.000115259546" ixz="4.62690774e-05" iyy="0.0029676028" iyz="-0.00115569771" izz="0.00317620058"/>
    </inertial>
    <visual name="right_l5_visual_0">
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><mesh filename="package://structdyn/scene/unit_sphere.obj" scale="0.06 0.06 0.06"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision name="right_l5_collision_0">
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.275" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j5_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j5"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j5_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_l6">
    <inertial>
      <origin xyz="-8.0726e-06 0.0085838 -0.0049566" rpy="0 0 0"/>
      <mass value="0.3292"/>
      <inertia ixx="0.000311050258" ixy="1.47707148e-06" ixz="-3.70737205e-07" iyy="0.000215489584" iyz="-8.45323625e-06" izz="0.000359760158"/>
    </inertial>
    <visual name="right_l6_visual_0">
      <origin xyz="0 0.015 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.05"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <collision name="right_l6_collision_0">
      <origin xyz="0 0.015 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.05"/></geometry>
    </collision>
  </link>
  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.57079632679 -0.17453 3.1416"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="4.545" effort="9.0"/>
    <dynamics damping="5.0"/>
  </joint>
  <transmission name="right_j6_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_j6"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_j6_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-06" ixy="0" ixz="0" iyy="1e-06" iyz="0" izz="1e-06"/>
    </inertial>
  </link>
  <joint name="right_hand" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.0245" rpy="0 0 1.57079632679"/>
  </joint>
  <drake:collision_filter_group name="sawyer_self">
    <drake:member link="base"/>
    <drake:member link="right_arm_base_link"/>
    <drake:member link="right_l0"/>
    <drake:member link="head"/>
    <drake:member link="right_l1"/>
    <drake:member link="right_l2"/>
    <drake:member link="right_l3"/>
    <drake:member link="right_l4"/>
    <drake:member link="right_l5"/>
    <drake:member link="right_l6"/>
    <drake:member link="right_hand"/>
    <drake:ignored_collision_filter_group name="sawyer_self"/>
  </drake:collision_filter_group>
</robot>
