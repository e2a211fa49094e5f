<?xml version="1.0"?>
<!-- laban's own low-DOF robot in the style of the in-house MS-RABOT / gestureBot of the
     LabanotationSuite gestureBotDesignKit (MIT): 2-DOF shoulders, a rigid arm (no elbow joint,
     the forearm follows the upper arm), a 2-DOF neck (yaw, pitch) and no torso joint.
     Dimensions and servo limits are laban's own round figures; primitive geometry only. -->
<robot name="gesturebot">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1.5"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><box size="0.14 0.2 0.3"/></geometry></collision>
  </link>
  <joint name="base_to_torso" type="fixed">
    <parent link="base_link"/><child link="torso"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="torso"/>

  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/><child link="Neck"/>
    <origin xyz="0 0 0.27" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" velocity="5.2" effort="1.5"/>
  </joint>
  <link name="Neck">
    <inertial><origin xyz="0 0 0.01" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="HeadPitch" type="revolute">
    <parent link="Neck"/><child link="Head"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.6109" upper="0.6109" velocity="5.2" effort="1.5"/>
  </joint>
  <link name="Head">
    <inertial><origin xyz="0.01 0 0.06" rpy="0 0 0"/><mass value="0.3"/><inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0006"/></inertial>
    <collision><origin xyz="0.01 0 0.06" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry></collision>
  </link>

  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/><child link="LShoulder"/>
    <origin xyz="0 0.13 0.22" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="5.2" effort="2.5"/>
  </joint>
  <link name="LShoulder">
    <inertial><origin xyz="0 0.01 0" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/><child link="LArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.2618" upper="1.7453" velocity="5.2" effort="2.5"/>
  </joint>
  <link name="LArm">
    <inertial><origin xyz="0.12 0 0" rpy="0 0 0"/><mass value="0.2"/><inertia ixx="2e-05" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0.12 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.025" length="0.24"/></geometry></collision>
  </link>
  <joint name="LElbow" type="fixed">
    <parent link="LArm"/><child link="LElbowFrame"/><origin xyz="0.13 0 0" rpy="0 0 0"/>
  </joint>
  <link name="LElbowFrame"/>
  <joint name="LWrist" type="fixed">
    <parent link="LArm"/><child link="LWristFrame"/><origin xyz="0.24 0 0" rpy="0 0 0"/>
  </joint>
  <link name="LWristFrame"/>

  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/><child link="RShoulder"/>
    <origin xyz="0 -0.13 0.22" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.618" upper="2.618" velocity="5.2" effort="2.5"/>
  </joint>
  <link name="RShoulder">
    <inertial><origin xyz="0 -0.01 0" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="1e-05" ixy="0" ixz="0" iyy="1e-05" iyz="0" izz="1e-05"/></inertial>
  </link>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/><child link="RArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.7453" upper="0.2618" velocity="5.2" effort="2.5"/>
  </joint>
  <link name="RArm">
    <inertial><origin xyz="0.12 0 0" rpy="0 0 0"/><mass value="0.2"/><inertia ixx="2e-05" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0.12 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.025" length="0.24"/></geometry></collision>
  </link>
  <joint name="RElbow" type="fixed">
    <parent link="RArm"/><child link="RElbowFrame"/><origin xyz="0.13 0 0" rpy="0 0 0"/>
  </joint>
  <link name="RElbowFrame"/>
  <joint name="RWrist" type="fixed">
    <parent link="RArm"/><child link="RWristFrame"/><origin xyz="0.24 0 0" rpy="0 0 0"/>
  </joint>
  <link name="RWristFrame"/>
</robot>
