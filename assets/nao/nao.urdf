<?xml version="1.0"?>
<!-- NAO H25 V5/V6, written for RG-VLMD Studio from the published joint table (origins, axes,
     limits, velocity limits: reference/nao/NAO_FACTS.md). Frame: X forward, Y left, Z up; metres,
     radians. Visual geometry is simple primitives sized like NAO's links; LHand/RHand take an
     open fraction 0..1 (their URDF range), as in NAOqi. -->
<robot name="NaoH25V50">
 <material name="white"><color rgba="0.93 0.93 0.95 1"/></material>
 <material name="grey"><color rgba="0.55 0.57 0.62 1"/></material>
 <material name="dark"><color rgba="0.15 0.16 0.2 1"/></material>
 <link name="base_link"/>
 <link name="torso">
  <visual><origin xyz="-0.005 0 0.045" rpy="0 0 0"/><geometry><box size="0.085 0.13 0.16"/></geometry><material name="white"/></visual>
  <visual><origin xyz="0 0 0.115" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.02"/></geometry><material name="grey"/></visual>
 </link>
 <link name="Neck">
  <visual><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><cylinder radius="0.018" length="0.04"/></geometry><material name="grey"/></visual>
 </link>
 <link name="Head">
  <visual><origin xyz="0.0 0 0.065" rpy="0 0 0"/><geometry><box size="0.105 0.13 0.105"/></geometry><material name="white"/></visual>
  <visual><origin xyz="0.01 0 0.045" rpy="1.5707963267949 0 0"/><geometry><cylinder radius="0.02" length="0.134"/></geometry><material name="grey"/></visual>
  <visual><origin xyz="0.054 0 0.06" rpy="0 0 0"/><geometry><box size="0.012 0.09 0.03"/></geometry><material name="dark"/></visual>
 </link>
 <link name="LShoulder">
  <visual><origin xyz="0 0.0 0" rpy="1.5707963267949 0 0"/><geometry><cylinder radius="0.028" length="0.036"/></geometry><material name="white"/></visual>
 </link>
 <link name="LBicep">
  <visual><origin xyz="0.055 0.008 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.024" length="0.085"/></geometry><material name="white"/></visual>
 </link>
 <link name="LElbow">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
 </link>
 <link name="LForeArm">
  <visual><origin xyz="0.03 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.021" length="0.05"/></geometry><material name="white"/></visual>
 </link>
 <link name="l_wrist">
  <visual><origin xyz="0.04 0 -0.006" rpy="0 0 0"/><geometry><box size="0.055 0.03 0.045"/></geometry><material name="white"/></visual>
 </link>
 <link name="l_gripper">
  <visual><origin xyz="0.012 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.025 0.015"/></geometry><material name="grey"/></visual>
 </link>
 <link name="RShoulder">
  <visual><origin xyz="0 0.0 0" rpy="1.5707963267949 0 0"/><geometry><cylinder radius="0.028" length="0.036"/></geometry><material name="white"/></visual>
 </link>
 <link name="RBicep">
  <visual><origin xyz="0.055 -0.008 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.024" length="0.085"/></geometry><material name="white"/></visual>
 </link>
 <link name="RElbow">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
 </link>
 <link name="RForeArm">
  <visual><origin xyz="0.03 0 0" rpy="0 1.5707963267949 0"/><geometry><cylinder radius="0.021" length="0.05"/></geometry><material name="white"/></visual>
 </link>
 <link name="r_wrist">
  <visual><origin xyz="0.04 0 -0.006" rpy="0 0 0"/><geometry><box size="0.055 0.03 0.045"/></geometry><material name="white"/></visual>
 </link>
 <link name="r_gripper">
  <visual><origin xyz="0.012 0 0" rpy="0 0 0"/><geometry><box size="0.03 0.025 0.015"/></geometry><material name="grey"/></visual>
 </link>
 <link name="LPelvis">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="grey"/></visual>
 </link>
 <link name="LHip">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.022"/></geometry><material name="grey"/></visual>
 </link>
 <link name="LThigh">
  <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.034" length="0.09"/></geometry><material name="white"/></visual>
 </link>
 <link name="LTibia">
  <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.095"/></geometry><material name="white"/></visual>
 </link>
 <link name="LAnklePitch">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="grey"/></visual>
 </link>
 <link name="l_ankle">
  <visual><origin xyz="0.02 0 -0.03" rpy="0 0 0"/><geometry><box size="0.16 0.088 0.03"/></geometry><material name="white"/></visual>
 </link>
 <link name="RPelvis">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="grey"/></visual>
 </link>
 <link name="RHip">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.022"/></geometry><material name="grey"/></visual>
 </link>
 <link name="RThigh">
  <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.034" length="0.09"/></geometry><material name="white"/></visual>
 </link>
 <link name="RTibia">
  <visual><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><cylinder radius="0.03" length="0.095"/></geometry><material name="white"/></visual>
 </link>
 <link name="RAnklePitch">
  <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry><material name="grey"/></visual>
 </link>
 <link name="r_ankle">
  <visual><origin xyz="0.02 0 -0.03" rpy="0 0 0"/><geometry><box size="0.16 0.088 0.03"/></geometry><material name="white"/></visual>
 </link>
 <link name="gaze"/>
 <link name="CameraTop_frame"/>
 <link name="CameraBottom_frame"/>
 <link name="l_sole"/>
 <link name="r_sole"/>
 <joint name="base_link_fixedjoint" type="fixed"><parent link="base_link"/><child link="torso"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>
 <joint name="gaze_joint" type="fixed"><parent link="Head"/><child link="gaze"/><origin xyz="0.05871 0 0.06364" rpy="0 0 0"/></joint>
 <joint name="CameraTop_sensor_fixedjoint" type="fixed"><parent link="Head"/><child link="CameraTop_frame"/><origin xyz="0.05871 0 0.06364" rpy="0 0.0209435 0"/></joint>
 <joint name="CameraBottom_sensor_fixedjoint" type="fixed"><parent link="Head"/><child link="CameraBottom_frame"/><origin xyz="0.05071 0 0.01774" rpy="0 0.692896 0"/></joint>
 <joint name="LLeg_effector_fixedjoint" type="fixed"><parent link="l_ankle"/><child link="l_sole"/><origin xyz="0 0 -0.04511" rpy="0 0 0"/></joint>
 <joint name="RLeg_effector_fixedjoint" type="fixed"><parent link="r_ankle"/><child link="r_sole"/><origin xyz="0 0 -0.04511" rpy="0 0 0"/></joint>
 <joint name="HeadYaw" type="revolute">
  <parent link="torso"/><child link="Neck"/>
  <origin xyz="0 0 0.1265" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
 </joint>
 <joint name="HeadPitch" type="revolute">
  <parent link="Neck"/><child link="Head"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-0.671952" upper="0.514872" velocity="7.19407" effort="1.532"/>
 </joint>
 <joint name="LShoulderPitch" type="revolute">
  <parent link="torso"/><child link="LShoulder"/>
  <origin xyz="0 0.098 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.329"/>
 </joint>
 <joint name="LShoulderRoll" type="revolute">
  <parent link="LShoulder"/><child link="LBicep"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="-0.314159" upper="1.32645" velocity="7.19407" effort="1.7835"/>
 </joint>
 <joint name="LElbowYaw" type="revolute">
  <parent link="LBicep"/><child link="LElbow"/>
  <origin xyz="0.105 0.015 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
 </joint>
 <joint name="LElbowRoll" type="revolute">
  <parent link="LElbow"/><child link="LForeArm"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="-1.54462" upper="-0.0349066" velocity="7.19407" effort="1.532"/>
 </joint>
 <joint name="LWristYaw" type="revolute">
  <parent link="LForeArm"/><child link="l_wrist"/>
  <origin xyz="0.05595 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-1.82387" upper="1.82387" velocity="24.6229" effort="0.4075"/>
 </joint>
 <joint name="LHand" type="revolute">
  <parent link="l_wrist"/><child link="l_gripper"/>
  <origin xyz="0.05775 0 -0.01231" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="0" upper="1" velocity="8.33" effort="0.292"/>
 </joint>
 <joint name="RShoulderPitch" type="revolute">
  <parent link="torso"/><child link="RShoulder"/>
  <origin xyz="0 -0.098 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.329"/>
 </joint>
 <joint name="RShoulderRoll" type="revolute">
  <parent link="RShoulder"/><child link="RBicep"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="-1.32645" upper="0.314159" velocity="7.19407" effort="1.783"/>
 </joint>
 <joint name="RElbowYaw" type="revolute">
  <parent link="RBicep"/><child link="RElbow"/>
  <origin xyz="0.105 -0.015 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-2.08567" upper="2.08567" velocity="8.26797" effort="1.547"/>
 </joint>
 <joint name="RElbowRoll" type="revolute">
  <parent link="RElbow"/><child link="RForeArm"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  <limit lower="0.0349066" upper="1.54462" velocity="7.19407" effort="1.532"/>
 </joint>
 <joint name="RWristYaw" type="revolute">
  <parent link="RForeArm"/><child link="r_wrist"/>
  <origin xyz="0.05595 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-1.82387" upper="1.82387" velocity="24.6229" effort="0.4075"/>
 </joint>
 <joint name="RHand" type="revolute">
  <parent link="r_wrist"/><child link="r_gripper"/>
  <origin xyz="0.05775 0 -0.01213" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="0" upper="1" velocity="8.33" effort="0.292"/>
 </joint>
 <joint name="LHipYawPitch" type="revolute">
  <parent link="torso"/><child link="LPelvis"/>
  <origin xyz="0 0.05 -0.085" rpy="0 0 0"/><axis xyz="0 0.707106 -0.707106"/>
  <limit lower="-1.14529" upper="0.740718" velocity="4.16174" effort="3.348"/>
 </joint>
 <joint name="LHipRoll" type="revolute">
  <parent link="LPelvis"/><child link="LHip"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-0.379435" upper="0.79046" velocity="4.16174" effort="3.348"/>
 </joint>
 <joint name="LHipPitch" type="revolute">
  <parent link="LHip"/><child link="LThigh"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-1.53589" upper="0.48398" velocity="6.40239" effort="3.023"/>
 </joint>
 <joint name="LKneePitch" type="revolute">
  <parent link="LThigh"/><child link="LTibia"/>
  <origin xyz="0 0 -0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-0.0923279" upper="2.11255" velocity="6.40239" effort="3.023"/>
 </joint>
 <joint name="LAnklePitch" type="revolute">
  <parent link="LTibia"/><child link="LAnklePitch"/>
  <origin xyz="0 0 -0.1029" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-1.18944" upper="0.922581" velocity="6.40239" effort="3.023"/>
 </joint>
 <joint name="LAnkleRoll" type="revolute">
  <parent link="LAnklePitch"/><child link="l_ankle"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-0.397761" upper="0.768992" velocity="4.16174" effort="3.348"/>
 </joint>
 <joint name="RHipYawPitch" type="revolute">
  <parent link="torso"/><child link="RPelvis"/>
  <origin xyz="0 -0.05 -0.085" rpy="0 0 0"/><axis xyz="0 0.707106 0.707106"/>
  <limit lower="-1.14529" upper="0.740718" velocity="4.16174" effort="3.348"/>
  <mimic joint="LHipYawPitch" multiplier="1.0" offset="0"/>
 </joint>
 <joint name="RHipRoll" type="revolute">
  <parent link="RPelvis"/><child link="RHip"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-0.79046" upper="0.379435" velocity="4.16174" effort="3.348"/>
 </joint>
 <joint name="RHipPitch" type="revolute">
  <parent link="RHip"/><child link="RThigh"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-1.53589" upper="0.48398" velocity="6.40239" effort="3.0226"/>
 </joint>
 <joint name="RKneePitch" type="revolute">
  <parent link="RThigh"/><child link="RTibia"/>
  <origin xyz="0 0 -0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-0.0923279" upper="2.11255" velocity="6.40239" effort="3.0226"/>
 </joint>
 <joint name="RAnklePitch" type="revolute">
  <parent link="RTibia"/><child link="RAnklePitch"/>
  <origin xyz="0 0 -0.1029" rpy="0 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-1.1863" upper="0.932006" velocity="6.40239" effort="3.0226"/>
 </joint>
 <joint name="RAnkleRoll" type="revolute">
  <parent link="RAnklePitch"/><child link="r_ankle"/>
  <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
  <limit lower="-0.768992" upper="0.397761" velocity="4.16174" effort="3.348"/>
 </joint>
</robot>
