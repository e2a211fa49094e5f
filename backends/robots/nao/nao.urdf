<?xml version="1.0"?>
<!-- laban's own mesh-free NAO V3.2 model (25 DOF, no fingers). Joint origins, axes, limits and
     inertias are the figures of nao_description (ros-naoqi, BSD); collision geometry is
     laban's own primitive shapes. -->
<robot name="nao">
  <link name="Neck">
    <inertial>
      <origin xyz="-3e-05 0 -0.02573" rpy="0 0 0"/>
      <mass value="0.05959"/>
      <inertia ixx="2.27831e-05" ixy="0" ixz="-2.84825e-08" iyy="2.37937e-05" iyz="-1.0416e-07" izz="5.49457e-06"/>
    </inertial>
  </link>
  <link name="Head">
    <inertial>
      <origin xyz="0.00383 0 0.05156" rpy="0 0 0"/>
      <mass value="0.47672"/>
      <inertia ixx="0.0036122" ixy="1.42859e-05" ixz="0.000289597" iyy="0.00342929" iyz="-2.22459e-05" izz="0.00156014"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <link name="gaze">
  </link>
  <link name="LPelvis">
    <inertial>
      <origin xyz="-0.00717 -0.01187 0.02705" rpy="0 0 0"/>
      <mass value="0.07244"/>
      <inertia ixx="2.74339e-05" ixy="1.27703e-06" ixz="-1.83038e-06" iyy="4.99292e-05" iyz="4.57891e-06" izz="5.3498e-05"/>
    </inertial>
  </link>
  <link name="LHip">
    <inertial>
      <origin xyz="-0.01649 0.00029 -0.00475" rpy="0 0 0"/>
      <mass value="0.1353"/>
      <inertia ixx="0.000132879" ixy="-2.89475e-09" ixz="2.81066e-06" iyy="0.000132815" iyz="-1.26199e-07" izz="0.000255348"/>
    </inertial>
  </link>
  <link name="LThigh">
    <inertial>
      <origin xyz="0.00131 0.00201 -0.05386" rpy="0 0 0"/>
      <mass value="0.39798"/>
      <inertia ixx="0.000509482" ixy="1.48043e-06" ixz="5.4425e-05" iyy="0.000469814" iyz="-1.13419e-05" izz="0.000302638"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 3.14159 0"/>
      <geometry><cylinder radius="0.022" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
  </link>
  <link name="LTibia">
    <inertial>
      <origin xyz="0.00471 0.0021 -0.04891" rpy="0 0 0"/>
      <mass value="0.29714"/>
      <inertia ixx="0.000468213" ixy="3.24443e-06" ixz="-2.82799e-05" iyy="0.000411872" iyz="5.21684e-06" izz="0.000185588"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05145" rpy="0 3.14159 0"/>
      <geometry><cylinder radius="0.022" length="0.1029"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
  </link>
  <link name="LAnklePitch">
    <inertial>
      <origin xyz="0.00142 0.00028 0.00638" rpy="0 0 0"/>
      <mass value="0.13892"/>
      <inertia ixx="3.31602e-05" ixy="5.81459e-09" ixz="3.47177e-06" iyy="6.6181e-05" iyz="2.54907e-07" izz="5.32289e-05"/>
    </inertial>
  </link>
  <link name="l_ankle">
    <inertial>
      <origin xyz="0.02489 0.0033 -0.03208" rpy="0 0 0"/>
      <mass value="0.16304"/>
      <inertia ixx="9.80337e-05" ixy="7.46444e-06" ixz="7.11645e-06" iyy="0.000374354" iyz="1.43763e-06" izz="0.000423717"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.16 0.08 0.02"/></geometry>
    </collision>
  </link>
  <link name="l_sole">
  </link>
  <link name="RPelvis">
    <inertial>
      <origin xyz="-0.00717 0.01187 0.02705" rpy="0 0 0"/>
      <mass value="0.07244"/>
      <inertia ixx="2.74339e-05" ixy="-1.27703e-06" ixz="-1.83038e-06" iyy="4.99292e-05" iyz="-4.57891e-06" izz="5.3498e-05"/>
    </inertial>
  </link>
  <link name="RHip">
    <inertial>
      <origin xyz="-0.01649 -0.00029 -0.00475" rpy="0 0 0"/>
      <mass value="0.1353"/>
      <inertia ixx="0.000132879" ixy="2.89475e-09" ixz="2.81066e-06" iyy="0.000132815" iyz="1.26199e-07" izz="0.000255348"/>
    </inertial>
  </link>
  <link name="RThigh">
    <inertial>
      <origin xyz="0.00131 -0.00201 -0.05386" rpy="0 0 0"/>
      <mass value="0.39798"/>
      <inertia ixx="0.000509482" ixy="-1.48043e-06" ixz="5.4425e-05" iyy="0.000469814" iyz="1.13419e-05" izz="0.000302638"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 3.14159 0"/>
      <geometry><cylinder radius="0.022" length="0.1"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
  </link>
  <link name="RTibia">
    <inertial>
      <origin xyz="0.00471 -0.0021 -0.04891" rpy="0 0 0"/>
      <mass value="0.29714"/>
      <inertia ixx="0.000468213" ixy="-3.24443e-06" ixz="-2.82799e-05" iyy="0.000411872" iyz="-5.21684e-06" izz="0.000185588"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.05145" rpy="0 3.14159 0"/>
      <geometry><cylinder radius="0.022" length="0.1029"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
      <geometry><sphere radius="0.022"/></geometry>
    </collision>
  </link>
  <link name="RAnklePitch">
    <inertial>
      <origin xyz="0.00142 -0.00028 0.00638" rpy="0 0 0"/>
      <mass value="0.13892"/>
      <inertia ixx="3.31602e-05" ixy="-5.81459e-09" ixz="3.47177e-06" iyy="6.6181e-05" iyz="-2.54907e-07" izz="5.32289e-05"/>
    </inertial>
  </link>
  <link name="r_ankle">
    <inertial>
      <origin xyz="0.02489 -0.0033 -0.03208" rpy="0 0 0"/>
      <mass value="0.16304"/>
      <inertia ixx="0.00038261" ixy="-2.78317e-07" ixz="-2.51856e-05" iyy="0.000374535" iyz="8.67053e-07" izz="0.000452988"/>
    </inertial>
    <collision>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.16 0.08 0.02"/></geometry>
    </collision>
  </link>
  <link name="r_sole">
  </link>
  <link name="base_link">
  </link>
  <link name="torso">
    <inertial>
      <origin xyz="-0.0048 0 0.04227" rpy="0 0 0"/>
      <mass value="1.02628"/>
      <inertia ixx="0.00304582" ixy="1.42859e-05" ixz="-1.27716e-05" iyy="0.00284625" iyz="-2.22459e-05" izz="0.00154349"/>
    </inertial>
    <collision>
      <origin xyz="-0.01 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.09 0.13 0.17"/></geometry>
    </collision>
  </link>
  <link name="LShoulder">
    <inertial>
      <origin xyz="-0.00178 -0.02507 0.00019" rpy="0 0 0"/>
      <mass value="0.06984"/>
      <inertia ixx="2.71212e-05" ixy="1.092e-06" ixz="-6.48989e-09" iyy="1.38254e-05" iyz="-3.76769e-07" izz="2.90286e-05"/>
    </inertial>
  </link>
  <link name="LBicep">
    <inertial>
      <origin xyz="0.02067 0.00388 0.00362" rpy="0 0 0"/>
      <mass value="0.12166"/>
      <inertia ixx="5.58921e-05" ixy="7.81779e-06" ixz="7.53876e-06" iyy="0.000148637" iyz="-1.97852e-06" izz="0.000130405"/>
    </inertial>
    <collision>
      <origin xyz="0.045 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.028" length="0.09"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.028"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.028"/></geometry>
    </collision>
  </link>
  <link name="LElbow">
    <inertial>
      <origin xyz="-0.02573 -1e-05 -0.0002" rpy="0 0 0"/>
      <mass value="0.05959"/>
      <inertia ixx="5.49223e-06" ixy="-7.08749e-09" ixz="3.7436e-07" iyy="2.2795e-05" iyz="5.70918e-09" izz="2.37796e-05"/>
    </inertial>
  </link>
  <link name="LForeArm">
    <inertial>
      <origin xyz="0.0194 0.00304 0.0025" rpy="0 0 0"/>
      <mass value="0.0377"/>
      <inertia ixx="1.2127e-05" ixy="9.08795e-07" ixz="3.9219e-07" iyy="1.61446e-05" iyz="7.966e-08" izz="1.52257e-05"/>
    </inertial>
    <collision>
      <origin xyz="0.025275 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.025" length="0.05055"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.05055 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <link name="l_wrist">
    <inertial>
      <origin xyz="0.03241 0.00268 -0.00272" rpy="0 0 0"/>
      <mass value="0.14314"/>
      <inertia ixx="5.48391e-05" ixy="4.21084e-06" ixz="-1.25566e-06" iyy="0.000120895" iyz="7.74367e-07" izz="0.00011473"/>
    </inertial>
    <collision>
      <origin xyz="0.029 0 -0.00795" rpy="0 1.83836 0"/>
      <geometry><cylinder radius="0.02" length="0.0601399"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.058 0 -0.0159" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <link name="l_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
  </link>
  <link name="RShoulder">
    <inertial>
      <origin xyz="-0.00178 0.02507 0.00019" rpy="0 0 0"/>
      <mass value="0.06984"/>
      <inertia ixx="2.71212e-05" ixy="-1.092e-06" ixz="-6.48989e-09" iyy="1.38254e-05" iyz="3.76769e-07" izz="2.90286e-05"/>
    </inertial>
  </link>
  <link name="RBicep">
    <inertial>
      <origin xyz="0.02067 -0.00388 0.00362" rpy="0 0 0"/>
      <mass value="0.12166"/>
      <inertia ixx="5.58921e-05" ixy="-7.81779e-06" ixz="-6.54177e-06" iyy="0.000148637" iyz="1.97852e-06" izz="0.000130405"/>
    </inertial>
    <collision>
      <origin xyz="0.045 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.028" length="0.09"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.028"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.028"/></geometry>
    </collision>
  </link>
  <link name="RElbow">
    <inertial>
      <origin xyz="-0.02573 1e-05 -0.0002" rpy="0 0 0"/>
      <mass value="0.05959"/>
      <inertia ixx="5.49223e-06" ixy="7.08749e-09" ixz="3.7436e-07" iyy="2.2795e-05" iyz="-5.70918e-09" izz="2.37796e-05"/>
    </inertial>
  </link>
  <link name="RForeArm">
    <inertial>
      <origin xyz="0.0194 -0.00304 0.0025" rpy="0 0 0"/>
      <mass value="0.0377"/>
      <inertia ixx="1.2127e-05" ixy="-9.08795e-07" ixz="3.9219e-07" iyy="1.61446e-05" iyz="-7.966e-08" izz="1.52257e-05"/>
    </inertial>
    <collision>
      <origin xyz="0.025275 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.025" length="0.05055"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.05055 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
    </collision>
  </link>
  <link name="r_wrist">
    <inertial>
      <origin xyz="0.03241 -0.00268 -0.00272" rpy="0 0 0"/>
      <mass value="0.14314"/>
      <inertia ixx="5.48391e-05" ixy="-4.21084e-06" ixz="-1.25566e-06" iyy="0.000120895" iyz="-7.74367e-07" izz="0.00011473"/>
    </inertial>
    <collision>
      <origin xyz="0.029 0 -0.00795" rpy="0 1.83836 0"/>
      <geometry><cylinder radius="0.02" length="0.0601399"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.058 0 -0.0159" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <link name="r_gripper">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2e-06"/>
      <inertia ixx="1.1e-09" ixy="0" ixz="0" iyy="1.1e-09" iyz="0" izz="1.1e-09"/>
    </inertial>
  </link>
  <joint name="HeadYaw" type="revolute">
    <parent link="torso"/>
    <child link="Neck"/>
    <origin xyz="0 0 0.1265" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
  </joint>
  <joint name="HeadPitch" type="revolute">
    <parent link="Neck"/>
    <child link="Head"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.671952" upper="0.514872" velocity="7.19407" effort="1.532"/>
  </joint>
  <joint name="gaze_joint" type="fixed">
    <parent link="Head"/>
    <child link="gaze"/>
    <origin xyz="0.05871 0 0.06364" rpy="0 0 0"/>
  </joint>
  <joint name="LHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="LPelvis"/>
    <origin xyz="0 0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.707106 -0.707106"/>
    <limit lower="-1.14529" upper="0.740718" velocity="4.16174" effort="3.348"/>
  </joint>
  <joint name="LHipRoll" type="revolute">
    <parent link="LPelvis"/>
    <child link="LHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.379435" upper="0.79046" velocity="4.16174" effort="3.348"/>
  </joint>
  <joint name="LHipPitch" type="revolute">
    <parent link="LHip"/>
    <child link="LThigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.53589" upper="0.48398" velocity="6.40239" effort="3.023"/>
  </joint>
  <joint name="LKneePitch" type="revolute">
    <parent link="LThigh"/>
    <child link="LTibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0923279" upper="2.11255" velocity="6.40239" effort="3.023"/>
  </joint>
  <joint name="LAnklePitch" type="revolute">
    <parent link="LTibia"/>
    <child link="LAnklePitch"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.18944" upper="0.922581" velocity="6.40239" effort="3.023"/>
  </joint>
  <joint name="LAnkleRoll" type="revolute">
    <parent link="LAnklePitch"/>
    <child link="l_ankle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.397761" upper="0.768992" velocity="4.16174" effort="3.348"/>
  </joint>
  <joint name="LLeg_effector_fixedjoint" type="fixed">
    <parent link="l_ankle"/>
    <child link="l_sole"/>
    <origin xyz="0 0 -0.04511" rpy="0 0 0"/>
  </joint>
  <joint name="RHipYawPitch" type="revolute">
    <parent link="torso"/>
    <child link="RPelvis"/>
    <origin xyz="0 -0.05 -0.085" rpy="0 0 0"/>
    <axis xyz="0 0.707106 0.707106"/>
    <limit lower="-1.14529" upper="0.740718" velocity="4.16174" effort="3.348"/>
    <mimic joint="LHipYawPitch" multiplier="1.0" offset="0"/>
  </joint>
  <joint name="RHipRoll" type="revolute">
    <parent link="RPelvis"/>
    <child link="RHip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.79046" upper="0.379435" velocity="4.16174" effort="3.348"/>
  </joint>
  <joint name="RHipPitch" type="revolute">
    <parent link="RHip"/>
    <child link="RThigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.53589" upper="0.48398" velocity="6.40239" effort="3.0226"/>
  </joint>
  <joint name="RKneePitch" type="revolute">
    <parent link="RThigh"/>
    <child link="RTibia"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.0923279" upper="2.11255" velocity="6.40239" effort="3.0226"/>
  </joint>
  <joint name="RAnklePitch" type="revolute">
    <parent link="RTibia"/>
    <child link="RAnklePitch"/>
    <origin xyz="0 0 -0.1029" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.1863" upper="0.932006" velocity="6.40239" effort="3.0226"/>
  </joint>
  <joint name="RAnkleRoll" type="revolute">
    <parent link="RAnklePitch"/>
    <child link="r_ankle"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.768992" upper="0.397761" velocity="4.16174" effort="3.348"/>
  </joint>
  <joint name="RLeg_effector_fixedjoint" type="fixed">
    <parent link="r_ankle"/>
    <child link="r_sole"/>
    <origin xyz="0 0 -0.04511" rpy="0 0 0"/>
  </joint>
  <joint name="base_link_fixedjoint" type="fixed">
    <parent link="base_link"/>
    <child link="torso"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="LShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="LShoulder"/>
    <origin xyz="0 0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.329"/>
  </joint>
  <joint name="LShoulderRoll" type="revolute">
    <parent link="LShoulder"/>
    <child link="LBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.64934" velocity="7.19407" effort="1.7835"/>
  </joint>
  <joint name="LElbowYaw" type="revolute">
    <parent link="LBicep"/>
    <child link="LElbow"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
  </joint>
  <joint name="LElbowRoll" type="revolute">
    <parent link="LElbow"/>
    <child link="LForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.56207" upper="-0.00872665" velocity="7.19407" effort="1.532"/>
  </joint>
  <joint name="LWristYaw" type="revolute">
    <parent link="LForeArm"/>
    <child link="l_wrist"/>
    <origin xyz="0.05055 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="5.03144" effort="0.3891"/>
  </joint>
  <joint name="LHand" type="revolute">
    <parent link="l_wrist"/>
    <child link="l_gripper"/>
    <origin xyz="0.058 0 -0.0159" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1" velocity="3.71" effort="0.292"/>
  </joint>
  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/>
    <child link="RShoulder"/>
    <origin xyz="0 -0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.329"/>
  </joint>
  <joint name="RShoulderRoll" type="revolute">
    <parent link="RShoulder"/>
    <child link="RBicep"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.64934" upper="-0.00872665" velocity="7.19407" effort="1.783"/>
  </joint>
  <joint name="RElbowYaw" type="revolute">
    <parent link="RBicep"/>
    <child link="RElbow"/>
    <origin xyz="0.09 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
  </joint>
  <joint name="RElbowRoll" type="revolute">
    <parent link="RElbow"/>
    <child link="RForeArm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.00872665" upper="1.56207" velocity="7.19407" effort="1.532"/>
  </joint>
  <joint name="RWristYaw" type="revolute">
    <parent link="RForeArm"/>
    <child link="r_wrist"/>
    <origin xyz="0.05055 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.82387" upper="1.82387" velocity="5.03144" effort="0.3891"/>
  </joint>
  <joint name="RHand" type="revolute">
    <parent link="r_wrist"/>
    <child link="r_gripper"/>
    <origin xyz="0.058 0 -0.0159" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1" velocity="3.71" effort="0.292"/>
  </joint>
</robot>
