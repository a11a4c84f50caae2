<?xml version="1.0"?>
<!-- UR10 (CB3), written for twinpick from the published kinematic parameters (d1 0.1273, a2 -0.612,
     a3 -0.5723, d4 0.163941, d5 0.1157, d6 0.0922 m) with the link and joint names, joint origins and
     limits of the standard UR description (ROS-I default_kinematics.yaml, joint_limits.yaml).
     `base` is the controller's base frame: base -> tool0 equals the controller's DH kinematics.
     Masses are UR's official ones; inertia tensors are those of solid cylinders of each link's size
     (the upper arm's is URSim's), estimates until measured ones are at hand. `tcp` is our gripper's
     centre, 0.16 m beyond tool0. Geometry: cylinders that enclose each link. -->
<robot name="ur10">
  <link name="base_link">
  </link>
  <link name="base">
  </link>
  <link name="base_link_inertia">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00610633" ixy="0" ixz="0" iyy="0.00610633" iyz="0" izz="0.01125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.09"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.09"/></geometry>
    </collision>
  </link>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="0.021 -0.027 0.0" rpy="0 0 0"/>
      <mass value="7.1"/>
      <inertia ixx="0.0287307" ixy="0" ixz="0" iyy="0.0287307" iyz="0" izz="0.0199687"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.22"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.22"/></geometry>
    </collision>
  </link>
  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.232 0.0 0.158" rpy="0 0 0"/>
      <mass value="12.7"/>
      <inertia ixx="0.02814" ixy="0" ixz="0" iyy="0.77068" iyz="0" izz="0.76943"/>
    </inertial>
    <visual>
      <origin xyz="-0.306 0 0.1762" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.075" length="0.73"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.306 0 0.1762" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.075" length="0.73"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.2"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.2"/></geometry>
    </collision>
  </link>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.3323 0.0 0.068" rpy="0 0 0"/>
      <mass value="4.27"/>
      <inertia ixx="0.007686" ixy="0" ixz="0" iyy="0.120388" iyz="0" izz="0.120388"/>
    </inertial>
    <visual>
      <origin xyz="-0.286 0 0.05" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.065" length="0.66"/></geometry>
    </visual>
    <collision>
      <origin xyz="-0.286 0 0.05" rpy="0 1.5707963268 0"/>
      <geometry><cylinder radius="0.065" length="0.66"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.17"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.17"/></geometry>
    </collision>
  </link>
  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0.0 -0.018 0.007" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0034125" ixy="0" ixz="0" iyy="0.0034125" iyz="0" izz="0.002025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0.0 0.018 0.007" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0034125" ixy="0" ixz="0" iyy="0.0034125" iyz="0" izz="0.002025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
  </link>
  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.026" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.000243668" ixy="0" ixz="0" iyy="0.000243668" iyz="0" izz="0.000369562"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.06"/></geometry>
    </collision>
  </link>
  <link name="flange">
  </link>
  <link name="tool0">
  </link>
  <link name="tcp">
  </link>
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 3.1415926536"/>
  </joint>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.1415926536"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="330.0" velocity="2.0943951"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="330.0" velocity="2.0943951"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.612 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1415926536" upper="3.1415926536" effort="150.0" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.5723 0 0.163941" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56.0" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.1157 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56.0" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0922 0" rpy="1.5707963268 3.1415926536 3.1415926536"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853072" upper="6.2831853072" effort="56.0" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.5707963268 -1.5707963268"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.5707963268 0 1.5707963268"/>
  </joint>
  <joint name="tool0-tcp" type="fixed">
    <parent link="tool0"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
  </joint>
</robot>
