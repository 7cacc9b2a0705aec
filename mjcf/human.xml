<mujoco model="human">
  <compiler angle="radian" autolimits="true" />
  <visual>
    <global offwidth="1920" offheight="1080" />
  </visual>
  <asset>
    <texture name="skin" type="cube" builtin="flat" mark="random" random="0.1" width="128" height="128" rgb1="0.85 0.66 0.55" rgb2="0.75 0.55 0.45" />
    <material name="skin" texture="skin" />
    <texture name="shirt" type="cube" builtin="flat" mark="random" random="0.1" width="128" height="128" rgb1="0.20 0.35 0.65" rgb2="0.85 0.85 0.80" />
    <material name="shirt" texture="shirt" />
    <texture name="trousers" type="cube" builtin="flat" mark="random" random="0.1" width="128" height="128" rgb1="0.25 0.25 0.28" rgb2="0.65 0.55 0.40" />
    <material name="trousers" texture="trousers" />
    <texture name="shoe" type="cube" builtin="flat" mark="random" random="0.1" width="128" height="128" rgb1="0.15 0.10 0.08" rgb2="0.50 0.45 0.40" />
    <material name="shoe" texture="shoe" />
  </asset>
  <default>
    <default class="human">
      <geom contype="0" conaffinity="0" group="1" density="1000" />
      <joint type="hinge" damping="1" armature="0.01" />
      <site group="4" size="0.015" rgba="1 0.2 0.2 1" />
      <default class="limb">
        <geom type="capsule" />
      </default>
      <default class="trunk">
        <geom type="box" />
      </default>
      <default class="head">
        <geom type="capsule" />
      </default>
      <default class="root">
        <joint type="slide" damping="0" armature="0" />
      </default>
      <default class="root_rot">
        <joint damping="0" armature="0" />
      </default>
    </default>
  </default>
  <worldbody>
    <body name="pelvis" pos="0 0 0.901" childclass="human">
      <joint class="root" name="root_x" axis="1 0 0" />
      <joint class="root" name="root_y" axis="0 1 0" />
      <joint class="root" name="root_z" axis="0 0 1" ref="0.901" />
      <joint class="root_rot" name="root_yaw" axis="0 0 1" />
      <joint class="root_rot" name="root_pitch" axis="0 1 0" />
      <joint class="root_rot" name="root_roll" axis="1 0 0" />
      <geom name="pelvis" class="trunk" material="trousers" pos="0 0 0.0476" size="0.0935 0.153 0.07735" />
      <body name="chest" pos="0 0 0.119">
        <joint name="waist_flex" axis="0 1 0" range="-0.52 1.57" />
        <joint name="waist_bend" axis="1 0 0" range="-0.52 0.52" />
        <joint name="waist_twist" axis="0 0 1" range="-0.79 0.79" />
        <geom name="chest" class="trunk" material="shirt" pos="0 0 0.1955" size="0.1003 0.1615 0.1955" />
        <body name="head" pos="0 0 0.459">
          <geom name="neck" class="limb" material="skin" size="0.051" fromto="0 0 -0.068 0 0 0.0493" />
          <geom name="head" class="head" material="skin" pos="0 0 0.1085" size="0.0986 0.02465" />
          <site name="head" pos="0 0 0.1085" />
        </body>
        <body name="left_upper_arm" pos="0 0.1904 0.357">
          <joint name="left_shoulder_flex" axis="0 -1 0" range="-1.05 3.14" />
          <joint name="left_shoulder_abduct" axis="1 0 0" range="-0.35 3.14" />
          <joint name="left_shoulder_twist" axis="0 0 1" range="-1.57 1.57" />
          <geom name="left_upper_arm" class="limb" material="shirt" size="0.0442" fromto="0 0 0 0 0 -0.3162" />
          <site name="left_shoulder" />
          <body name="left_forearm" pos="0 0 -0.3162">
            <joint name="left_elbow" axis="0 -1 0" range="0 2.62" />
            <geom name="left_forearm" class="limb" material="shirt" size="0.034" fromto="0 0 0 0 0 -0.2482" />
            <geom name="left_hand" class="limb" material="skin" size="0.0255" fromto="0 0 -0.2482 0 0 -0.3604" />
            <site name="left_elbow" />
            <site name="left_wrist" pos="0 0 -0.2482" />
          </body>
        </body>
        <body name="right_upper_arm" pos="0 -0.1904 0.357">
          <joint name="right_shoulder_flex" axis="0 -1 0" range="-1.05 3.14" />
          <joint name="right_shoulder_abduct" axis="-1 0 0" range="-0.35 3.14" />
          <joint name="right_shoulder_twist" axis="0 0 -1" range="-1.57 1.57" />
          <geom name="right_upper_arm" class="limb" material="shirt" size="0.0442" fromto="0 0 0 0 0 -0.3162" />
          <site name="right_shoulder" />
          <body name="right_forearm" pos="0 0 -0.3162">
            <joint name="right_elbow" axis="0 -1 0" range="0 2.62" />
            <geom name="right_forearm" class="limb" material="shirt" size="0.034" fromto="0 0 0 0 0 -0.2482" />
            <geom name="right_hand" class="limb" material="skin" size="0.0255" fromto="0 0 -0.2482 0 0 -0.3604" />
            <site name="right_elbow" />
            <site name="right_wrist" pos="0 0 -0.2482" />
          </body>
        </body>
      </body>
      <body name="left_thigh" pos="0 0.0901 0">
        <joint name="left_hip_flex" axis="0 -1 0" range="-0.52 2.09" />
        <joint name="left_hip_abduct" axis="1 0 0" range="-0.52 0.79" />
        <joint name="left_hip_twist" axis="0 0 1" range="-0.79 0.79" />
        <geom name="left_thigh" class="limb" material="trousers" size="0.068" fromto="0 0 0 0 0 -0.4165" />
        <site name="left_hip" />
        <body name="left_shin" pos="0 0 -0.4165">
          <joint name="left_knee" axis="0 1 0" range="0 2.44" />
          <geom name="left_shin" class="limb" material="trousers" size="0.0476" fromto="0 0 0 0 0 -0.4182" />
          <site name="left_knee" />
          <body name="left_foot" pos="0 0 -0.4182">
            <joint name="left_ankle" axis="0 -1 0" range="-0.87 0.52" />
            <geom name="left_foot" class="trunk" material="shoe" pos="0.07235 0 -0.03315" size="0.1292 0.04675 0.03315" />
            <site name="left_ankle" />
            <site name="left_heel" pos="-0.05685 0 -0.0663" />
            <site name="left_toe" pos="0.2016 0 -0.0663" />
          </body>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.0901 0">
        <joint name="right_hip_flex" axis="0 -1 0" range="-0.52 2.09" />
        <joint name="right_hip_abduct" axis="-1 0 0" range="-0.52 0.79" />
        <joint name="right_hip_twist" axis="0 0 -1" range="-0.79 0.79" />
        <geom name="right_thigh" class="limb" material="trousers" size="0.068" fromto="0 0 0 0 0 -0.4165" />
        <site name="right_hip" />
        <body name="right_shin" pos="0 0 -0.4165">
          <joint name="right_knee" axis="0 1 0" range="0 2.44" />
          <geom name="right_shin" class="limb" material="trousers" size="0.0476" fromto="0 0 0 0 0 -0.4182" />
          <site name="right_knee" />
          <body name="right_foot" pos="0 0 -0.4182">
            <joint name="right_ankle" axis="0 -1 0" range="-0.87 0.52" />
            <geom name="right_foot" class="trunk" material="shoe" pos="0.07235 0 -0.03315" size="0.1292 0.04675 0.03315" />
            <site name="right_ankle" />
            <site name="right_heel" pos="-0.05685 0 -0.0663" />
            <site name="right_toe" pos="0.2016 0 -0.0663" />
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
