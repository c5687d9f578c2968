<!--
  Kinova Gen3 7-DoF arm with a parallel two-finger gripper (Robotiq 2F-85 class).

  Built from the published Gen3 kinematics (ros_kortex URDF joint origins, Kinova user guide
  masses and limits) with simple geometry; no third-party meshes. Every joint turns about its
  local +z; body frames sit at the joint origins, so each link's capsule runs from its joint to
  the next joint's origin.

  Low-level control, as the Gen3 runs in torque mode (see glovebox_env/haptics/slave_controller.py): a
  Cartesian impedance at the TCP towards the mocap body tcp_target (site-transmission servos,
  evaluated by MuJoCo every physics step), a posture torque projected into the task's null space
  (set by the controller each env step), and
  gravity compensation routed through the actuators (actuatorgravcomp). The joint effort
  qfrc_actuator (J^T F + posture + gravity) therefore carries the gravity load, the payload
  and any contact, clamped at the Gen3 torque trip thresholds (actuatorfrcrange).
  The gripper's eighth "joint" is the left finger slide; the right finger mirrors it.
-->
<mujoco model="gen3">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="gen3">
      <joint axis="0 0 1" armature="0.1" damping="0.05" actuatorgravcomp="true"/>
      <geom type="capsule" rgba="0.75 0.75 0.78 1" contype="1" conaffinity="1" group="2"/>
      <default class="gen3_large">
        <joint actuatorfrcrange="-105 105"/>
      </default>
      <default class="gen3_small">
        <joint armature="0.05" actuatorfrcrange="-52 52"/>
      </default>
      <default class="tcp_translation">
        <position kp="2000" kv="110" forcerange="-80 80"/>
      </default>
      <default class="tcp_rotation">
        <position kp="60" kv="2" forcerange="-10 10"/>
      </default>
      <default class="posture">
        <motor ctrlrange="-20 20"/>
      </default>
      <default class="gripper">
        <joint type="slide" axis="0 1 0" range="0 0.0425" armature="0.01" damping="2"
               actuatorgravcomp="true" actuatorfrcrange="-120 120"/>
        <geom type="box" rgba="0.2 0.2 0.22 1" friction="1.5 0.05 0.002" condim="4"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The commanded TCP pose (set by the slave controller each haptic tick). -->
    <body name="tcp_target" mocap="true" pos="0.0013501 -0.3366725 0.4337281" quat="0.7071068 0.7071068 0 0">
      <site name="tcp_target_site" size="0.012" rgba="0.1 0.9 0.1 0.5" group="4"/>
    </body>
    <!-- Mounted on the glovebox floor at (0, 0.25, 0), base +x facing the operator (-y). -->
    <body name="base_link" childclass="gen3" gravcomp="1" pos="0 0.25 0" euler="0 0 -1.5707963267949">
      <geom name="base_link_geom" type="cylinder" fromto="0 0 0 0 0 0.15" size="0.05" mass="1.697"/>
      <body name="shoulder_link" pos="0 0 0.15643" euler="3.14159265358979 0 0" gravcomp="1">
        <joint name="joint_1" class="gen3_large"/>
        <geom name="shoulder_link_geom" fromto="0 0 0 0 0.005375 -0.12838" size="0.05" mass="1.3773"/>
        <body name="half_arm_1_link" pos="0 0.005375 -0.12838" euler="1.5707963267949 0 0" gravcomp="1">
          <joint name="joint_2" class="gen3_large" range="-2.2497 2.2497"/>
          <geom name="half_arm_1_link_geom" fromto="0 0 0 0 -0.21038 -0.006375" size="0.045" mass="1.1636"/>
          <body name="half_arm_2_link" pos="0 -0.21038 -0.006375" euler="-1.5707963267949 0 0" gravcomp="1">
            <joint name="joint_3" class="gen3_large"/>
            <geom name="half_arm_2_link_geom" fromto="0 0 0 0 0.006375 -0.21038" size="0.045" mass="1.1636"/>
            <body name="forearm_link" pos="0 0.006375 -0.21038" euler="1.5707963267949 0 0" gravcomp="1">
              <joint name="joint_4" class="gen3_large" range="-2.5796 2.5796"/>
              <geom name="forearm_link_geom" fromto="0 0 0 0 -0.20843 -0.006375" size="0.04" mass="0.9302"/>
              <body name="spherical_wrist_1_link" pos="0 -0.20843 -0.006375" euler="-1.5707963267949 0 0" gravcomp="1">
                <joint name="joint_5" class="gen3_small"/>
                <geom name="spherical_wrist_1_link_geom" fromto="0 0 0 0 0.00017505 -0.10593" size="0.035" mass="0.6781"/>
                <body name="spherical_wrist_2_link" pos="0 0.00017505 -0.10593" euler="1.5707963267949 0 0" gravcomp="1">
                  <joint name="joint_6" class="gen3_small" range="-2.0996 2.0996"/>
                  <geom name="spherical_wrist_2_link_geom" fromto="0 0 0 0 -0.10593 -0.00017505" size="0.035" mass="0.6781"/>
                  <body name="bracelet_link" pos="0 -0.10593 -0.00017505" euler="-1.5707963267949 0 0" gravcomp="1">
                    <joint name="joint_7" class="gen3_small"/>
                    <geom name="bracelet_link_geom" type="cylinder" fromto="0 0 0 0 0 -0.055" size="0.035" mass="0.5"/>
                    <!-- Tool flange: the gripper's +z points away from the wrist. -->
                    <body name="gripper_base" pos="0 0 -0.061525" euler="3.14159265358979 0 0" gravcomp="1">
                      <site name="ft_site" size="0.01" rgba="1 0.5 0 1" group="4"/>
                      <geom name="gripper_body_geom" type="cylinder" fromto="0 0 0 0 0 0.07" size="0.04" mass="0.6"/>
                      <geom name="gripper_palm_geom" type="box" pos="0 0 0.085" size="0.02 0.055 0.015" mass="0.2"/>
                      <site name="tcp" pos="0 0 0.13" size="0.008" rgba="0 1 0 1" group="4"/>
                      <camera name="wrist_camera" pos="0.07 0 0.02" euler="3.14159265358979 0 1.5707963267949" fovy="80"/>
                      <body name="left_finger" pos="0 0 0.1" childclass="gripper" gravcomp="1">
                        <joint name="finger_left"/>
                        <geom name="left_finger_pad" pos="0 0.006 0.03" size="0.011 0.006 0.027" mass="0.05"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.1" childclass="gripper" gravcomp="1">
                        <joint name="finger_right" axis="0 -1 0"/>
                        <geom name="right_finger_pad" pos="0 -0.006 0.03" size="0.011 0.006 0.027" mass="0.05"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- Base and shoulder overlap at every pose; without this pair every step pays for contacts. -->
    <exclude name="exclude_base_shoulder" body1="base_link" body2="shoulder_link"/>
    <exclude name="exclude_fingers" body1="left_finger" body2="right_finger"/>
  </contact>

  <equality>
    <joint name="finger_mirror" joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <!-- Cartesian impedance at the TCP: six servos on the TCP pose relative to the mocap
         target (translation in the target frame [N/m, N s/m], rotation vector [N m/rad,
         N m s/rad]); force caps bound contact forces. -->
    <position name="tcp_x" site="tcp" refsite="tcp_target_site" class="tcp_translation" gear="1 0 0 0 0 0"/>
    <position name="tcp_y" site="tcp" refsite="tcp_target_site" class="tcp_translation" gear="0 1 0 0 0 0"/>
    <position name="tcp_z" site="tcp" refsite="tcp_target_site" class="tcp_translation" gear="0 0 1 0 0 0"/>
    <position name="tcp_rx" site="tcp" refsite="tcp_target_site" class="tcp_rotation" gear="0 0 0 1 0 0"/>
    <position name="tcp_ry" site="tcp" refsite="tcp_target_site" class="tcp_rotation" gear="0 0 0 0 1 0"/>
    <position name="tcp_rz" site="tcp" refsite="tcp_target_site" class="tcp_rotation" gear="0 0 0 0 0 1"/>
    <!-- Joint torques [N m] set by the slave controller: a posture pull projected into the
         task's null space, which resolves the arm's redundancy. -->
    <motor name="posture_1" joint="joint_1" class="posture"/>
    <motor name="posture_2" joint="joint_2" class="posture"/>
    <motor name="posture_3" joint="joint_3" class="posture"/>
    <motor name="posture_4" joint="joint_4" class="posture"/>
    <motor name="posture_5" joint="joint_5" class="posture"/>
    <motor name="posture_6" joint="joint_6" class="posture"/>
    <motor name="posture_7" joint="joint_7" class="posture"/>
    <position name="actuator_gripper" joint="finger_left" kp="6000" kv="60" ctrlrange="0 0.0425"
              forcerange="-100 100"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>
</mujoco>
