<?xml version="1.0"?>
<!-- The cell's top-down 3-finger gripper (the paper's 3D-printed adaptive gripper, modelled): a
     palm whose frame is tool0, three fingers 120 degrees apart hinged 0.06 m from the axis and
     0.06 m below tool0, 0.10 m long, so straight fingertips sit at the TCP height (0.16 m). Each finger
     opens outward to -0.7 rad (tips 0.124 m from the axis, for bowls) and closes inward to 0.6435 rad
     (asin 0.6), where the tips meet on the axis; a finger stops earlier on an object. The hinges sit
     wide so that, closing on a box, no finger's upper part lands on the box's top edge. Servo limits: 1.5 N m, 2.0 rad/s. `gripper_tcp` is the
     TCP the cell plans with. -->
<robot name="three_finger_gripper">
  <link name="gripper_base">
    <inertial><origin xyz="0 0 0.03" rpy="0 0 0"/><mass value="0.6"/><inertia ixx="0.00081375" ixy="0" ixz="0" iyy="0.00081375" iyz="0" izz="0.00126750"/></inertial>
    <visual><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.06"/></geometry></visual>
    <collision><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.06"/></geometry></collision>
  </link>
  <link name="gripper_tcp"/>
  <!-- The calibration marker: a 2 cm sphere on a stalk off the palm's side, between fingers 0
       and 1, seen by the camera from above; visual only. The cell finds it by its colour
       (the renderer draws links named marker* magenta) and knows where it sits in the TCP
       frame from this drawing. -->
  <link name="marker">
    <visual><origin xyz="0 0.1 0.02" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></visual>
    <visual><origin xyz="0 0.0725 0.02" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.005" length="0.035"/></geometry></visual>
  </link>
  <joint name="gripper_base-marker" type="fixed"><parent link="gripper_base"/><child link="marker"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
  <joint name="gripper_base-tcp" type="fixed"><parent link="gripper_base"/><child link="gripper_tcp"/><origin xyz="0 0 0.16" rpy="0 0 0"/></joint>
  <link name="finger_0_link">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="0.00004333" ixy="0" ixz="0" iyy="0.00004260" iyz="0" izz="0.00000260"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></collision>
  </link>
  <link name="finger_0_tip"/>
  <joint name="finger_0_joint" type="revolute"><parent link="gripper_base"/><child link="finger_0_link"/>
    <origin xyz="0.0600000000 0.0000000000 0.06" rpy="0 0 0.0000000000"/>
    <axis xyz="0 -1 0"/><limit lower="-0.7" upper="0.6435011088" effort="1.5" velocity="2.0"/></joint>
  <joint name="finger_0_tip_joint" type="fixed"><parent link="finger_0_link"/><child link="finger_0_tip"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <link name="finger_1_link">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="0.00004333" ixy="0" ixz="0" iyy="0.00004260" iyz="0" izz="0.00000260"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></collision>
  </link>
  <link name="finger_1_tip"/>
  <joint name="finger_1_joint" type="revolute"><parent link="gripper_base"/><child link="finger_1_link"/>
    <origin xyz="-0.0300000000 0.0519615242 0.06" rpy="0 0 2.0943951024"/>
    <axis xyz="0 -1 0"/><limit lower="-0.7" upper="0.6435011088" effort="1.5" velocity="2.0"/></joint>
  <joint name="finger_1_tip_joint" type="fixed"><parent link="finger_1_link"/><child link="finger_1_tip"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
  <link name="finger_2_link">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="0.00004333" ixy="0" ixz="0" iyy="0.00004260" iyz="0" izz="0.00000260"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></visual>
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><box size="0.015 0.02 0.1"/></geometry></collision>
  </link>
  <link name="finger_2_tip"/>
  <joint name="finger_2_joint" type="revolute"><parent link="gripper_base"/><child link="finger_2_link"/>
    <origin xyz="-0.0300000000 -0.0519615242 0.06" rpy="0 0 4.1887902048"/>
    <axis xyz="0 -1 0"/><limit lower="-0.7" upper="0.6435011088" effort="1.5" velocity="2.0"/></joint>
  <joint name="finger_2_tip_joint" type="fixed"><parent link="finger_2_link"/><child link="finger_2_tip"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
</robot>
