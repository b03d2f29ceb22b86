<mujoco model="planar3r">
  <!-- Planar 3R arm: three hinges about world z, 0.5 m links along x in the xy plane; site ee at the tip (x along the last link, z = world z). Floor sits 0.1 m below the arm. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <statistic center="0.6 0 0" extent="1.8"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
    <global offwidth="1280" offheight="960"/>
  </visual>

  <asset>
    <!-- A light sky instead of black: gradient skybox (videos, the viewer). -->
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.93 0.95 0.98" rgb2="0.70 0.78 0.88"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77"
             width="512" height="512" mark="edge" markrgb="0.6 0.62 0.65"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0"/>
    <material name="base" rgba="0.25 0.25 0.28 1" specular="0.3" shininess="0.4"/>
    <material name="link_a" rgba="0.85 0.35 0.30 1" specular="0.3" shininess="0.4"/>
    <material name="link_b" rgba="0.30 0.65 0.40 1" specular="0.3" shininess="0.4"/>
    <material name="link_c" rgba="0.30 0.45 0.85 1" specular="0.3" shininess="0.4"/>
    <material name="joint" rgba="0.18 0.18 0.20 1" specular="0.3" shininess="0.4"/>
  </asset>

  <default>
    <default class="arm">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
      <site group="2"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.5 -1.5 3" dir="-0.4 0.4 -1" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <light name="fill" pos="-1.5 1.5 2.5" dir="0.4 -0.4 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" pos="0 0 -0.1" material="floor" contype="0" conaffinity="0"/>
    <geom name="base" type="cylinder" fromto="0 0 -0.1 0 0 -0.04" size="0.06" material="base" contype="0" conaffinity="0"/>
    <body name="link1" pos="0 0 0" childclass="arm">
      <inertial pos="0.25 0 0" mass="1" quat="0.707106781 0 0.707106781 0" diaginertia="0.0210583 0.0210583 0.00045"/>
      <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-3.141592653589793 3.141592653589793" damping="0.1" armature="0.05"/>
      <geom name="joint1_housing" type="cylinder" fromto="0 0 -0.04 0 0 0.04" size="0.04" material="joint"/>
      <geom name="link1" type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" material="link_a"/>
      <body name="link2" pos="0.5 0 0">
        <inertial pos="0.25 0 0" mass="1" quat="0.707106781 0 0.707106781 0" diaginertia="0.0210583 0.0210583 0.00045"/>
        <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-3.141592653589793 3.141592653589793" damping="0.1" armature="0.05"/>
        <geom name="joint2_housing" type="cylinder" fromto="0 0 -0.04 0 0 0.04" size="0.04" material="joint"/>
        <geom name="link2" type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" material="link_b"/>
        <body name="link3" pos="0.5 0 0">
          <inertial pos="0.25 0 0" mass="1" quat="0.707106781 0 0.707106781 0" diaginertia="0.0210583 0.0210583 0.00045"/>
          <joint name="joint3" type="hinge" axis="0 0 1" limited="true" range="-3.141592653589793 3.141592653589793" damping="0.1" armature="0.05"/>
          <geom name="joint3_housing" type="cylinder" fromto="0 0 -0.04 0 0 0.04" size="0.04" material="joint"/>
          <geom name="link3" type="capsule" fromto="0 0 0 0.5 0 0" size="0.03" material="link_c"/>
          <site name="ee" pos="0.5 0 0" size="0.015" rgba="1 0.2 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" joint="joint1" gear="1" ctrlrange="-20 20"/>
    <motor name="joint2" joint="joint2" gear="1" ctrlrange="-20 20"/>
    <motor name="joint3" joint="joint3" gear="1" ctrlrange="-20 20"/>
  </actuator>

  <custom>
    <numeric name="qprr_qdot_max" data="2 2 2"/>
    <numeric name="qprr_kp" data="300 200 100"/>
    <numeric name="qprr_kd" data="42 20 6.5"/>
    <numeric name="qprr_home" data="0.3 0.6 0.6"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0.3 0.6 0.6"/>
  </keyframe>
</mujoco>
