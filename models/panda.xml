<mujoco model="panda">
  <!-- Franka Emika Panda built from the manufacturer's modified (Craig) DH table. Body i = DH frame i, hinge about local z; site ee = DH flange frame. Verified against tests/dh.py (tests/test_models.py). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <statistic center="0.2 0 0.5" extent="1.2"/>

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
    <material name="link_a" rgba="0.92 0.92 0.94 1" specular="0.3" shininess="0.4"/>
    <material name="link_b" rgba="0.55 0.70 0.90 1" specular="0.3" shininess="0.4"/>
    <material name="joint" rgba="0.18 0.18 0.20 1" specular="0.3" shininess="0.4"/>
    <material name="tool" rgba="0.85 0.45 0.15 1" specular="0.3" shininess="0.4"/>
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
    <geom name="floor" type="plane" size="3 3 0.05" pos="0 0 0" material="floor" contype="0" conaffinity="0"/>
    <geom name="base" type="capsule" fromto="0 0 0 0 0 0.14" size="0.07" material="base" contype="0" conaffinity="0"/>
    <body name="link1" pos="0 0 0.333" childclass="arm">
      <inertial pos="0 0 -0.095" mass="4.5" diaginertia="0.0175875 0.0175875 0.0081"/>
      <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.5" armature="0.1"/>
      <geom name="joint1_housing" type="cylinder" fromto="0 0 -0.07 0 0 0.07" size="0.068" material="joint"/>
      <geom name="link1" type="capsule" fromto="0 0 -0.19 0 0 0" size="0.06" material="link_a"/>
      <body name="link2" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
        <inertial pos="0 -0.158 0" mass="1.5" quat="0.707106781 0.707106781 0 0" diaginertia="0.013832 0.013832 0.0027"/>
        <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-1.7628 1.7628" damping="0.5" armature="0.1"/>
        <geom name="joint2_housing" type="cylinder" fromto="0 0 -0.07 0 0 0.07" size="0.068" material="joint"/>
        <geom name="link2" type="capsule" fromto="0 0 0 0 -0.316 0" size="0.06" material="link_b"/>
        <body name="link3" pos="0 -0.316 0" quat="0.7071067811865476 0.7071067811865476 0 0">
          <inertial pos="0.04125 0 0" mass="3" quat="0.707106781 0 0.707106781 0" diaginertia="0.00397031 0.00397031 0.0045375"/>
          <joint name="joint3" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.5" armature="0.1"/>
          <geom name="joint3_housing" type="cylinder" fromto="0 0 -0.065 0 0 0.065" size="0.063" material="joint"/>
          <geom name="link3" type="capsule" fromto="0 0 0 0.0825 0 0" size="0.055" material="link_a"/>
          <body name="link4" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
            <inertial pos="-0.04125 0.192 0" mass="3.5" quat="0.707106781 -0.69133158 -0.148528269 0" diaginertia="0.04764 0.04764 0.00529375"/>
            <joint name="joint4" type="hinge" axis="0 0 1" limited="true" range="-3.0718 -0.0698" damping="0.5" armature="0.1"/>
            <geom name="joint4_housing" type="cylinder" fromto="0 0 -0.065 0 0 0.065" size="0.063" material="joint"/>
            <geom name="link4" type="capsule" fromto="0 0 0 -0.0825 0.384 0" size="0.055" material="link_b"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="0.7071067811865476 -0.7071067811865476 0 0">
              <inertial pos="0 0 -0.06" mass="2.5" diaginertia="0.0045625 0.0045625 0.003125"/>
              <joint name="joint5" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.2" armature="0.05"/>
              <geom name="joint5_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.058" material="joint"/>
              <geom name="link5" type="capsule" fromto="0 0 -0.12 0 0 0" size="0.05" material="link_a"/>
              <body name="link6" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
                <inertial pos="0.044 0 0" mass="1.8" quat="0.707106781 0 0.707106781 0" diaginertia="0.00207285 0.00207285 0.0018225"/>
                <joint name="joint6" type="hinge" axis="0 0 1" limited="true" range="-0.0175 3.7525" damping="0.2" armature="0.05"/>
                <geom name="joint6_housing" type="cylinder" fromto="0 0 -0.055 0 0 0.055" size="0.053" material="joint"/>
                <geom name="link6" type="capsule" fromto="0 0 0 0.088 0 0" size="0.045" material="link_b"/>
                <body name="link7" pos="0.088 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
                  <inertial pos="0 0 0.0535" mass="1" diaginertia="0.00135408 0.00135408 0.0008"/>
                  <joint name="joint7" type="hinge" axis="0 0 1" limited="true" range="-2.8973 2.8973" damping="0.2" armature="0.05"/>
                  <geom name="joint7_housing" type="cylinder" fromto="0 0 -0.05 0 0 0.05" size="0.048" material="joint"/>
                  <geom name="link7" type="capsule" fromto="0 0 0 0 0 0.107" size="0.04" material="link_a"/>
                  <geom name="flange" type="cylinder" fromto="0 0 0.097 0 0 0.107" size="0.045" material="tool"/>
                  <site name="ee" pos="0 0 0.107" size="0.012" rgba="1 0.2 0.2 1"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" joint="joint1" gear="1" ctrlrange="-87 87"/>
    <motor name="joint2" joint="joint2" gear="1" ctrlrange="-87 87"/>
    <motor name="joint3" joint="joint3" gear="1" ctrlrange="-87 87"/>
    <motor name="joint4" joint="joint4" gear="1" ctrlrange="-87 87"/>
    <motor name="joint5" joint="joint5" gear="1" ctrlrange="-12 12"/>
    <motor name="joint6" joint="joint6" gear="1" ctrlrange="-12 12"/>
    <motor name="joint7" joint="joint7" gear="1" ctrlrange="-12 12"/>
  </actuator>

  <custom>
    <numeric name="qprr_qdot_max" data="2.175 2.175 2.175 2.175 2.61 2.61 2.61"/>
    <numeric name="qprr_kp" data="600 600 500 500 150 150 80"/>
    <numeric name="qprr_kd" data="75 80 50 40 6 6 4"/>
    <numeric name="qprr_home" data="0 -0.785398 0 -2.356194 0 1.570796 0.785398"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0 -0.785398 0 -2.356194 0 1.570796 0.785398"/>
  </keyframe>
</mujoco>
