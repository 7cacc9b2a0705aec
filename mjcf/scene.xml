<mujoco model="scene">
  <include file="human.xml"/>
  <statistic center="0 0 0.9" extent="3"/>
  <visual>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <map znear="0.01" zfar="50"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" width="512" height="512"
      rgb1="0.55 0.52 0.48" rgb2="0.45 0.43 0.40" mark="random" random="0.2" markrgb="0.3 0.3 0.3"/>
    <material name="floor" texture="floor" texrepeat="4 4" texuniform="true"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 -2 5" dir="0.2 0.4 -1" directional="true" diffuse="0.35 0.35 0.35"
      castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" group="2"/>
    <camera name="view" pos="0 -4 1" xyaxes="1 0 0 0 0 1" fovy="45"/>
  </worldbody>
</mujoco>
