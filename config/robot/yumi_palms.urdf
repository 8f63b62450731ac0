<?xml version="1.0"?>
<!-- A YuMi-like dual-arm robot with flat palms, written for this project from public kinematic
     numbers (joint origins, axes, limits). Collision geometry: a capsule per link, a box per palm.
     Frames: world = body frame, z up, x forward. Joint order per arm (chain order):
     j1, j2, j7, j3, j4, j5, j6. The tip frame (yumi_tip_*) is the centre of the palm contact
     face; its y axis is the contact face normal, pointing from the face into the palm. -->
<robot name="yumi_palms">
  <link name="yumi_body">
    <collision>
      <origin xyz="-0.1 0 0.21" rpy="0 0 0"/>
      <geometry><box size="0.2 0.3 0.38"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94" upper="2.94" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_1_r">
    <collision>
      <origin xyz="0.015 0 0.05" rpy="0 0.2914567945 0"/>
      <geometry><capsule radius="0.045" length="0.104403"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0 0.1" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="0.76" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_2_r">
    <collision>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796327 -0.1718684773 0.1718684773"/>
      <geometry><capsule radius="0.045" length="0.175414"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94" upper="2.94" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_7_r">
    <collision>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.4888755253 0"/>
      <geometry><capsule radius="0.04" length="0.0891759"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_7_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.16" upper="1.4" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_3_r">
    <collision>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796327 0.2412444544 -0.2412444544"/>
      <geometry><capsule radius="0.04" length="0.169519"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06" upper="5.06" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_4_r">
    <collision>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.2627339373 0"/>
      <geometry><capsule radius="0.035" length="0.103957"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.54" upper="2.41" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_5_r">
    <collision>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796327 0.7496990507 -0.7496990507"/>
      <geometry><capsule radius="0.035" length="0.0396232"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="0.027 0.029 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.0" upper="4.0" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_6_r">
  </link>
  <joint name="yumi_palm_joint_r" type="fixed">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_palm_r"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="yumi_palm_r">
    <collision>
      <origin xyz="0 -0.0357 0.09" rpy="0 0 0"/>
      <geometry><box size="0.103 0.0714 0.168"/></geometry>
    </collision>
  </link>
  <joint name="yumi_tip_joint_r" type="fixed">
    <parent link="yumi_palm_r"/>
    <child link="yumi_tip_r"/>
    <origin xyz="0 -0.0714 0.1434" rpy="0 0 0"/>
  </joint>
  <link name="yumi_tip_r"/>
  <joint name="yumi_joint_1_l" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_l"/>
    <origin xyz="0.05355 0.0725 0.41492" rpy="0.9781 -0.5716 2.318"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94" upper="2.94" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_1_l">
    <collision>
      <origin xyz="0.015 0 0.05" rpy="0 0.2914567945 0"/>
      <geometry><capsule radius="0.045" length="0.104403"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_2_l" type="revolute">
    <parent link="yumi_link_1_l"/>
    <child link="yumi_link_2_l"/>
    <origin xyz="0.03 0 0.1" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="0.76" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_2_l">
    <collision>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796327 -0.1718684773 0.1718684773"/>
      <geometry><capsule radius="0.045" length="0.175414"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_7_l" type="revolute">
    <parent link="yumi_link_2_l"/>
    <child link="yumi_link_7_l"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94" upper="2.94" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_7_l">
    <collision>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.4888755253 0"/>
      <geometry><capsule radius="0.04" length="0.0891759"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_3_l" type="revolute">
    <parent link="yumi_link_7_l"/>
    <child link="yumi_link_3_l"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.570796327 -1.570796327 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.16" upper="1.4" velocity="3.141592653589793" effort="40"/>
  </joint>
  <link name="yumi_link_3_l">
    <collision>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796327 0.2412444544 -0.2412444544"/>
      <geometry><capsule radius="0.04" length="0.169519"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_4_l" type="revolute">
    <parent link="yumi_link_3_l"/>
    <child link="yumi_link_4_l"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06" upper="5.06" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_4_l">
    <collision>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.2627339373 0"/>
      <geometry><capsule radius="0.035" length="0.103957"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_5_l" type="revolute">
    <parent link="yumi_link_4_l"/>
    <child link="yumi_link_5_l"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.54" upper="2.41" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_5_l">
    <collision>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796327 0.7496990507 -0.7496990507"/>
      <geometry><capsule radius="0.035" length="0.0396232"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_6_l" type="revolute">
    <parent link="yumi_link_5_l"/>
    <child link="yumi_link_6_l"/>
    <origin xyz="0.027 0.029 0" rpy="-1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.0" upper="4.0" velocity="6.98" effort="40"/>
  </joint>
  <link name="yumi_link_6_l">
  </link>
  <joint name="yumi_palm_joint_l" type="fixed">
    <parent link="yumi_link_6_l"/>
    <child link="yumi_palm_l"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="yumi_palm_l">
    <collision>
      <origin xyz="0 -0.0357 0.09" rpy="0 0 0"/>
      <geometry><box size="0.103 0.0714 0.168"/></geometry>
    </collision>
  </link>
  <joint name="yumi_tip_joint_l" type="fixed">
    <parent link="yumi_palm_l"/>
    <child link="yumi_tip_l"/>
    <origin xyz="0 -0.0714 0.1434" rpy="0 0 0"/>
  </joint>
  <link name="yumi_tip_l"/>
</robot>
