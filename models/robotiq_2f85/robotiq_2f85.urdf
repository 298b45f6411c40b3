<?xml version="1.0"?>
<!-- A two-finger parallel gripper modelled on the Robotiq 2F-85: 85 mm stroke
     (each finger 0 to 42.5 mm along its own axis), fingertip pads 22 x 6.35 x 37.5 mm,
     housing 75 x 84.9 x 92.7 mm, tool centre point (link "tcp") 0.145 m from the
     adapter along +z. The real linkage is replaced by two prismatic fingers; the
     joint value is the opening of that finger from the centre plane (m). -->
<robot name="robotiq_2f85" xmlns:drake="http://drake.mit.edu">
  <material name="gripper_dark"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="gripper_pad"><color rgba="0.85 0.85 0.85 1"/></material>
  <link name="robotiq_base">
    <inertial>
      <origin xyz="0 0 0.046" rpy="0 0 0"/>
      <mass value="0.636"/>
      <inertia ixx="0.000838" ixy="0" ixz="0" iyy="0.000754" iyz="0" izz="0.000680"/>
    </inertial>
    <visual name="housing_visual">
      <origin xyz="0 0 0.04635" rpy="0 0 0"/>
      <geometry><box size="0.075 0.0849 0.0927"/></geometry>
      <material name="gripper_dark"/>
    </visual>
    <collision name="housing_collision">
      <origin xyz="0 0 0.04635" rpy="0 0 0"/>
      <geometry><box size="0.075 0.0849 0.0927"/></geometry>
    </collision>
  </link>
  <link name="tcp">
    <inertial>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
  </link>
  <joint name="tcp_fixed" type="fixed">
    <parent link="robotiq_base"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.145" rpy="0 0 0"/>
  </joint>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.006 0.125" rpy="0 0 0"/>
      <mass value="0.031"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.2e-5" iyz="0" izz="2.0e-6"/>
    </inertial>
    <visual name="left_stem_visual">
      <origin xyz="0 0.012 0.1035" rpy="0 0 0"/>
      <geometry><box size="0.022 0.012 0.022"/></geometry>
      <material name="gripper_dark"/>
    </visual>
    <visual name="left_pad_visual">
      <origin xyz="0 0.003175 0.145" rpy="0 0 0"/>
      <geometry><box size="0.022 0.00635 0.0375"/></geometry>
      <material name="gripper_pad"/>
    </visual>
    <collision name="left_pad_collision">
      <origin xyz="0 0.003175 0.145" rpy="0 0 0"/>
      <geometry><box size="0.022 0.00635 0.0375"/></geometry>
      <!-- Soft pads (compliant hydroelastic, like the real gripper's rubber pads): a
           point-contact pad sinks through a hydroelastic cube at a 10 ms step. -->
      <drake:proximity_properties>
        <drake:rigid_hydroelastic/>
        <drake:hunt_crossley_dissipation value="5.0"/>
        <drake:mu_dynamic value="1.0"/>
        <drake:mu_static value="1.0"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="robotiq_base"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0425" velocity="0.15" effort="60"/>
    <dynamics damping="1.0"/>
  </joint>
  <transmission name="left_finger_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_finger_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_finger_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 -0.006 0.125" rpy="0 0 0"/>
      <mass value="0.031"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.2e-5" iyz="0" izz="2.0e-6"/>
    </inertial>
    <visual name="right_stem_visual">
      <origin xyz="0 -0.012 0.1035" rpy="0 0 0"/>
      <geometry><box size="0.022 0.012 0.022"/></geometry>
      <material name="gripper_dark"/>
    </visual>
    <visual name="right_pad_visual">
      <origin xyz="0 -0.003175 0.145" rpy="0 0 0"/>
      <geometry><box size="0.022 0.00635 0.0375"/></geometry>
      <material name="gripper_pad"/>
    </visual>
    <collision name="right_pad_collision">
      <origin xyz="0 -0.003175 0.145" rpy="0 0 0"/>
      <geometry><box size="0.022 0.00635 0.0375"/></geometry>
      <!-- Soft pads (compliant hydroelastic, like the real gripper's rubber pads): a
           point-contact pad sinks through a hydroelastic cube at a 10 ms step. -->
      <drake:proximity_properties>
        <drake:rigid_hydroelastic/>
        <drake:hunt_crossley_dissipation value="5.0"/>
        <drake:mu_dynamic value="1.0"/>
        <drake:mu_static value="1.0"/>
      </drake:proximity_properties>
    </collision>
  </link>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="robotiq_base"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.0425" velocity="0.15" effort="60"/>
    <dynamics damping="1.0"/>
  </joint>
  <transmission name="right_finger_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_finger_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_finger_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <drake:collision_filter_group name="gripper_self">
    <drake:member link="robotiq_base"/>
    <drake:member link="left_finger"/>
    <drake:member link="right_finger"/>
    <drake:ignored_collision_filter_group name="gripper_self"/>
  </drake:collision_filter_group>
</robot>
