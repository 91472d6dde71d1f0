<?xml version="1.0"?>
<robot name="athlete">
  <link name="chassis">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="400"/><inertia ixx="193.145833333" ixy="0" ixz="0" iyy="193.145833333" iyz="0" izz="378.125"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="1.375" length="0.35"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="1.15" length="0.35"/></geometry></collision>
  </link>
  <link name="leg0_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg0_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg0_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg0_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg0_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg0_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg0_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg0_foot"/>
  <joint name="leg0_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg0_hip"/><origin xyz="1.375 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_hip_pitch" type="revolute"><parent link="leg0_hip"/><child link="leg0_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_knee_pitch" type="revolute"><parent link="leg0_thigh"/><child link="leg0_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_knee_roll" type="revolute"><parent link="leg0_knee"/><child link="leg0_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_ankle_pitch" type="revolute"><parent link="leg0_shin"/><child link="leg0_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_ankle_roll" type="revolute"><parent link="leg0_ankle"/><child link="leg0_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_wheel" type="revolute"><parent link="leg0_fork"/><child link="leg0_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg0_foot_joint" type="fixed"><parent link="leg0_fork"/><child link="leg0_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
  <link name="leg1_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg1_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg1_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg1_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg1_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg1_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg1_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg1_foot"/>
  <joint name="leg1_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg1_hip"/><origin xyz="0.6875 1.1907849302 0" rpy="0 0 1.0471975512"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_hip_pitch" type="revolute"><parent link="leg1_hip"/><child link="leg1_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_knee_pitch" type="revolute"><parent link="leg1_thigh"/><child link="leg1_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_knee_roll" type="revolute"><parent link="leg1_knee"/><child link="leg1_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_ankle_pitch" type="revolute"><parent link="leg1_shin"/><child link="leg1_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_ankle_roll" type="revolute"><parent link="leg1_ankle"/><child link="leg1_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_wheel" type="revolute"><parent link="leg1_fork"/><child link="leg1_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg1_foot_joint" type="fixed"><parent link="leg1_fork"/><child link="leg1_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
  <link name="leg2_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg2_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg2_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg2_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg2_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg2_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg2_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg2_foot"/>
  <joint name="leg2_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg2_hip"/><origin xyz="-0.6875 1.1907849302 0" rpy="0 0 2.09439510239"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_hip_pitch" type="revolute"><parent link="leg2_hip"/><child link="leg2_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_knee_pitch" type="revolute"><parent link="leg2_thigh"/><child link="leg2_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_knee_roll" type="revolute"><parent link="leg2_knee"/><child link="leg2_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_ankle_pitch" type="revolute"><parent link="leg2_shin"/><child link="leg2_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_ankle_roll" type="revolute"><parent link="leg2_ankle"/><child link="leg2_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_wheel" type="revolute"><parent link="leg2_fork"/><child link="leg2_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg2_foot_joint" type="fixed"><parent link="leg2_fork"/><child link="leg2_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
  <link name="leg3_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg3_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg3_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg3_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg3_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg3_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg3_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg3_foot"/>
  <joint name="leg3_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg3_hip"/><origin xyz="-1.375 1.68388934883e-16 0" rpy="0 0 3.14159265359"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_hip_pitch" type="revolute"><parent link="leg3_hip"/><child link="leg3_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_knee_pitch" type="revolute"><parent link="leg3_thigh"/><child link="leg3_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_knee_roll" type="revolute"><parent link="leg3_knee"/><child link="leg3_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_ankle_pitch" type="revolute"><parent link="leg3_shin"/><child link="leg3_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_ankle_roll" type="revolute"><parent link="leg3_ankle"/><child link="leg3_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_wheel" type="revolute"><parent link="leg3_fork"/><child link="leg3_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg3_foot_joint" type="fixed"><parent link="leg3_fork"/><child link="leg3_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
  <link name="leg4_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg4_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg4_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg4_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg4_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg4_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg4_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg4_foot"/>
  <joint name="leg4_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg4_hip"/><origin xyz="-0.6875 -1.1907849302 0" rpy="0 0 4.18879020479"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_hip_pitch" type="revolute"><parent link="leg4_hip"/><child link="leg4_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_knee_pitch" type="revolute"><parent link="leg4_thigh"/><child link="leg4_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_knee_roll" type="revolute"><parent link="leg4_knee"/><child link="leg4_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_ankle_pitch" type="revolute"><parent link="leg4_shin"/><child link="leg4_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_ankle_roll" type="revolute"><parent link="leg4_ankle"/><child link="leg4_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_wheel" type="revolute"><parent link="leg4_fork"/><child link="leg4_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg4_foot_joint" type="fixed"><parent link="leg4_fork"/><child link="leg4_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
  <link name="leg5_hip">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="10"/><inertia ixx="0.072" ixy="0" ixz="0" iyy="0.0693333333333" iyz="0" izz="0.0693333333333"/></inertial>
    <visual><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></visual>
    <collision><origin xyz="0.1 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.12" length="0.2"/></geometry></collision>
  </link>
  <link name="leg5_thigh">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="20"/><inertia ixx="0.081" ixy="0" ixz="0" iyy="2.05716666667" iyz="0" izz="2.05716666667"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.09" length="0.9"/></geometry></collision>
  </link>
  <link name="leg5_knee">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="3"/><inertia ixx="0.0096" ixy="0" ixz="0" iyy="0.00480025" iyz="0" izz="0.00480025"/></inertial>
  </link>
  <link name="leg5_shin">
    <inertial><origin xyz="0.55 0 0" rpy="0 0 0"/><mass value="18"/><inertia ixx="0.0576" ixy="0" ixz="0" iyy="1.8438" iyz="0" izz="1.8438"/></inertial>
    <visual><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="1.1"/></geometry></visual>
    <collision><origin xyz="0.55 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.08" length="0.9"/></geometry></collision>
  </link>
  <link name="leg5_ankle">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="4"/><inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.00490033333333" iyz="0" izz="0.00490033333333"/></inertial>
  </link>
  <link name="leg5_fork">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="8"/><inertia ixx="0.0144" ixy="0" ixz="0" iyy="0.0672" iyz="0" izz="0.0672"/></inertial>
    <visual><origin xyz="0.15 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.3"/></geometry></visual>
    <collision><origin xyz="0.075 0 0" rpy="0 1.57079632679 0"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>
  <link name="leg5_wheel_link">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="12"/><inertia ixx="0.2275" ixy="0" ixz="0" iyy="0.375" iyz="0" izz="0.2275"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="1.57079632679 0 0"/><geometry><cylinder radius="0.25" length="0.2"/></geometry></collision>
  </link>
  <link name="leg5_foot"/>
  <joint name="leg5_hip_yaw" type="revolute"><parent link="chassis"/><child link="leg5_hip"/><origin xyz="0.6875 -1.1907849302 0" rpy="0 0 5.23598775598"/><axis xyz="0 0 1"/><limit lower="-1.05" upper="1.05" velocity="0.4" effort="900"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_hip_pitch" type="revolute"><parent link="leg5_hip"/><child link="leg5_thigh"/><origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-1.4" upper="1.4" velocity="0.4" effort="1700"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_knee_pitch" type="revolute"><parent link="leg5_thigh"/><child link="leg5_knee"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.3" upper="2.9" velocity="0.4" effort="1500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_knee_roll" type="revolute"><parent link="leg5_knee"/><child link="leg5_shin"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_ankle_pitch" type="revolute"><parent link="leg5_shin"/><child link="leg5_ankle"/><origin xyz="1.1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2.2" upper="2.2" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_ankle_roll" type="revolute"><parent link="leg5_ankle"/><child link="leg5_fork"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159265359" upper="3.14159265359" velocity="0.8" effort="500"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_wheel" type="revolute"><parent link="leg5_fork"/><child link="leg5_wheel_link"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-10000" upper="10000" velocity="4" effort="300"/><dynamics damping="0" friction="0"/></joint>
  <joint name="leg5_foot_joint" type="fixed"><parent link="leg5_fork"/><child link="leg5_foot"/><origin xyz="0.55 0 0" rpy="0 -1.57079632679 0"/></joint>
</robot>
