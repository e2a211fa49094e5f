<?xml version="1.0"?>
<!-- laban's own mesh-free Pepper 1.0 model (17 DOF, no fingers or wheels). Joint origins, axes,
     limits and inertias are the figures of pepper_description (ros-naoqi, Apache-2.0);
     collision geometry is laban's own primitive shapes. -->
<robot name="pepper">
  <link name="Neck">
    <inertial>
      <origin xyz="-0.00207 0 -0.02636" rpy="0 0 0"/>
      <mass value="0.27391"/>
      <inertia ixx="0.000343501" ixy="0" ixz="-1.88563e-05" iyy="0.000493898" iyz="2.09863e-06" izz="0.000215252"/>
    </inertial>
  </link>
  <link name="Head">
    <inertial>
      <origin xyz="0.00312 0 0.11152" rpy="0 0 0"/>
      <mass value="1.51893"/>
      <inertia ixx="0.00597209" ixy="0" ixz="0.000125138" iyy="0.0059054" iyz="4.3428e-07" izz="0.00570374"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><sphere radius="0.095"/></geometry>
    </collision>
  </link>
  <link name="Hip">
    <inertial>
      <origin xyz="0.00032 0 -0.06039" rpy="0 0 0"/>
      <mass value="1.02338"/>
      <inertia ixx="0.00502422" ixy="0" ixz="-2.54911e-05" iyy="0.00640971" iyz="0.000159449" izz="0.00441082"/>
    </inertial>
  </link>
  <link name="Pelvis">
    <inertial>
      <origin xyz="0.00237 0 -0.09654" rpy="0 0 0"/>
      <mass value="2.45917"/>
      <inertia ixx="0.034351" ixy="0" ixz="0.000223034" iyy="0.0303122" iyz="-8.37542e-05" izz="0.0143771"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.134" rpy="0 3.14159 0"/>
      <geometry><cylinder radius="0.07" length="0.268"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.268" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <link name="Tibia">
    <inertial>
      <origin xyz="0.00220451 0 -0.185729" rpy="0 0 0"/>
      <mass value="11.6015"/>
      <inertia ixx="0.129229" ixy="-0.000401943" ixz="0.00048556" iyy="0.122839" iyz="-1.01666e-08" izz="0.108168"/>
    </inertial>
    <collision>
      <origin xyz="-0.02 0 -0.19" rpy="0 0 0"/>
      <geometry><box size="0.36 0.36 0.28"/></geometry>
    </collision>
  </link>
  <link name="base_footprint">
  </link>
  <link name="base_link">
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="0.00322 0 -0.01029" rpy="0 0 0"/>
      <mass value="3.99533"/>
      <inertia ixx="0.0452761" ixy="0" ixz="0.00499091" iyy="0.0432702" iyz="-0.000266886" izz="0.0258881"/>
    </inertial>
    <collision>
      <origin xyz="-0.02 0 0" rpy="0 0 0"/>
      <geometry><box size="0.16 0.18 0.26"/></geometry>
    </collision>
  </link>
  <link name="LShoulder">
    <inertial>
      <origin xyz="0.00018 -0.01856 0.00099" rpy="0 0 0"/>
      <mass value="0.3125"/>
      <inertia ixx="0.000361198" ixy="-1.98347e-06" ixz="6.35907e-07" iyy="0.000137229" iyz="-5.68878e-06" izz="0.000399194"/>
    </inertial>
  </link>
  <link name="LBicep">
    <inertial>
      <origin xyz="0.08151 0.01284 -0.01017" rpy="0 0 0"/>
      <mass value="0.50527"/>
      <inertia ixx="0.000500872" ixy="-3.55918e-05" ixz="8.51263e-05" iyy="0.00126284" iyz="9.06813e-06" izz="0.00115718"/>
    </inertial>
    <collision>
      <origin xyz="0.0906 0.0075 6.5e-05" rpy="0 1.57008 0.0825931"/>
      <geometry><cylinder radius="0.045" length="0.18182"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.1812 0.015 0.00013" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <link name="LElbow">
    <inertial>
      <origin xyz="-0.02297 -0.00019 0.00119" rpy="0 0 0"/>
      <mass value="0.27495"/>
      <inertia ixx="0.000122971" ixy="9.86024e-07" ixz="-2.55838e-05" iyy="0.000331766" iyz="-1.98925e-06" izz="0.000303047"/>
    </inertial>
  </link>
  <link name="LForeArm">
    <inertial>
      <origin xyz="0.0593 0.00271 -0.01014" rpy="0 0 0"/>
      <mass value="0.16579"/>
      <inertia ixx="0.00156513" ixy="1.47517e-05" ixz="-6.05746e-05" iyy="0.00173219" iyz="-1.7619e-07" izz="0.000273081"/>
    </inertial>
    <collision>
      <origin xyz="0.075 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.035" length="0.15"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <link name="l_wrist">
    <inertial>
      <origin xyz="0.03536 -0.00072 -0.00207" rpy="0 0 0"/>
      <mass value="0.27555"/>
      <inertia ixx="0.000151643" ixy="1.06629e-05" ixz="2.89509e-06" iyy="0.000431099" iyz="-3.13715e-06" izz="0.000456172"/>
    </inertial>
  </link>
  <link name="l_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
    <collision>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <link name="RShoulder">
    <inertial>
      <origin xyz="0.00018 0.01856 0.00099" rpy="0 0 0"/>
      <mass value="0.3125"/>
      <inertia ixx="0.000361198" ixy="1.98347e-06" ixz="6.35907e-07" iyy="0.000137229" iyz="5.68878e-06" izz="0.000399194"/>
    </inertial>
  </link>
  <link name="RBicep">
    <inertial>
      <origin xyz="0.08151 -0.01284 -0.01017" rpy="0 0 0"/>
      <mass value="0.50527"/>
      <inertia ixx="0.000500872" ixy="3.55918e-05" ixz="8.51263e-05" iyy="0.00126284" iyz="-9.06813e-06" izz="0.00115718"/>
    </inertial>
    <collision>
      <origin xyz="0.0906 -0.0075 6.5e-05" rpy="0 1.57008 -0.0825931"/>
      <geometry><cylinder radius="0.045" length="0.18182"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.1812 -0.015 0.00013" rpy="0 0 0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <link name="RElbow">
    <inertial>
      <origin xyz="-0.02297 0.00019 0.00119" rpy="0 0 0"/>
      <mass value="0.27495"/>
      <inertia ixx="0.000122971" ixy="-9.86024e-07" ixz="-2.55838e-05" iyy="0.000331766" iyz="1.98925e-06" izz="0.000303047"/>
    </inertial>
  </link>
  <link name="RForeArm">
    <inertial>
      <origin xyz="0.0593 -0.00271 -0.01014" rpy="0 0 0"/>
      <mass value="0.16579"/>
      <inertia ixx="0.00156513" ixy="-1.47517e-05" ixz="-6.05746e-05" iyy="0.00173219" iyz="1.7619e-07" izz="0.000273081"/>
    </inertial>
    <collision>
      <origin xyz="0.075 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.035" length="0.15"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <link name="r_wrist">
    <inertial>
      <origin xyz="0.03536 0.00072 -0.00207" rpy="0 0 0"/>
      <mass value="0.27555"/>
      <inertia ixx="0.000151643" ixy="-1.06629e-05" ixz="2.89509e-06" iyy="0.000431099" iyz="3.13715e-06" izz="0.000456172"/>
    </inertial>
  </link>
  <link name="r_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
    <collision>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>
  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/>
    <child link="Neck"/>
    <origin xyz="-0.038 0 0.1699" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <joint name="HeadPitch" type="revolute">
    <parent link="Neck"/>
    <child link="Head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.706858" upper="0.637045" velocity="9.22756" effort="2.666"/>
  </joint>
  <joint name="HipRoll" type="revolute">
    <parent link="torso"/>
    <child link="Hip"/>
    <origin xyz="2e-05 0 -0.139" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.514872" upper="0.514872" velocity="2.27032" effort="10.1884"/>
  </joint>
  <joint name="HipPitch" type="revolute">
    <parent link="Hip"/>
    <child link="Pelvis"/>
    <origin xyz="0 0 -0.079" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.03847" upper="1.03847" velocity="2.93276" effort="19.787"/>
  </joint>
  <joint name="KneePitch" type="revolute">
    <parent link="Pelvis"/>
    <child link="Tibia"/>
    <origin xyz="0 0 -0.268" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.514872" upper="0.514872" velocity="2.93276" effort="27.702"/>
  </joint>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="Tibia"/>
    <child link="base_footprint"/>
    <origin xyz="0 0 -0.334" rpy="0 0 0"/>
  </joint>
  <joint name="base_link_fixedjoint" type="fixed">
    <parent link="base_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="LShoulder"/>
    <origin xyz="-0.057 0.14974 0.08682" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/>
    <child link="LBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.56207" velocity="9.22756" effort="2.666"/>
  </joint>
  <joint name="LElbowYaw" type="revolute">
    <parent link="LBicep"/>
    <child link="LElbow"/>
    <origin xyz="0.1812 0.015 0.00013" rpy="0 -0.157079 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <joint name="LElbowRoll" type="revolute">
    <parent link="LElbow"/>
    <child link="LForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00872665" velocity="9.22756" effort="2.666"/>
  </joint>
  <joint name="LWristYaw" type="revolute">
    <parent link="LForeArm"/>
    <child link="l_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="17.3835" effort="0.2014"/>
  </joint>
  <joint name="LHand" type="revolute">
    <parent link="l_wrist"/>
    <child link="l_gripper"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.02" upper="0.98" velocity="12.56" effort="0.144"/>
  </joint>
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="RShoulder"/>
    <origin xyz="-0.057 -0.14974 0.08682" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/>
    <child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00872665" velocity="9.22756" effort="2.666"/>
  </joint>
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/>
    <child link="RElbow"/>
    <origin xyz="0.1812 -0.015 0.00013" rpy="0 -0.157079 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="7.33998" effort="5.428"/>
  </joint>
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/>
    <child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.56207" velocity="9.22756" effort="2.666"/>
  </joint>
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/>
    <child link="r_wrist"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="17.3835" effort="0.2014"/>
  </joint>
  <joint name="RHand" type="revolute">
    <parent link="r_wrist"/>
    <child link="r_gripper"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.02" upper="0.98" velocity="12.56" effort="0.144"/>
  </joint>
</robot>
