<mujoco model="ur5e">
  <!-- Universal Robots UR5e built from the manufacturer's standard DH table. Body i = DH frame i-1 rotated by theta_i (hinge about local z); site ee = DH frame 6. Verified against tests/dh.py (tests/test_models.py). -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <statistic center="-0.3 0 0.4" extent="1.3"/>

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
    <material name="link_a" rgba="0.70 0.78 0.86 1" specular="0.3" shininess="0.4"/>
    <material name="link_b" rgba="0.90 0.90 0.92 1" specular="0.3" shininess="0.4"/>
    <material name="joint" rgba="0.15 0.35 0.60 1" specular="0.3" shininess="0.4"/>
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
    <geom name="base" type="cylinder" fromto="0 0 0 0 0 0.04" size="0.075" material="base" contype="0" conaffinity="0"/>
    <body name="shoulder_pan_link" pos="0 0 0" childclass="arm">
      <inertial pos="0 0 0.08125" mass="3.7" diaginertia="0.0114719 0.0114719 0.00666"/>
      <joint name="shoulder_pan" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.5" armature="0.1"/>
      <geom name="shoulder_pan_housing" type="cylinder" fromto="0 0 -0.075 0 0 0.075" size="0.07" material="joint"/>
      <geom name="shoulder_pan_link_z" type="capsule" fromto="0 0 0 0 0 0.1625" size="0.06" material="link_a"/>
      <body name="shoulder_lift_link" pos="0 0 0.1625" quat="0.7071067811865476 0.7071067811865476 0 0">
        <inertial pos="-0.2125 0 0" mass="8.393" quat="0.707106781 0 -0.707106781 0" diaginertia="0.133886 0.133886 0.0151074"/>
        <joint name="shoulder_lift" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.5" armature="0.1"/>
        <geom name="shoulder_lift_housing" type="cylinder" fromto="0 0 -0.075 0 0 0.075" size="0.07" material="joint"/>
        <geom name="shoulder_lift_link_x" type="capsule" fromto="0 0 0 -0.425 0 0" size="0.06" material="link_b"/>
        <body name="elbow_link" pos="-0.425 0 0">
          <inertial pos="-0.1961 0 0" mass="2.275" quat="0.707106781 0 -0.707106781 0" diaginertia="0.0303136 0.0303136 0.00230344"/>
          <joint name="elbow" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.5" armature="0.1"/>
          <geom name="elbow_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.055" material="joint"/>
          <geom name="elbow_link_x" type="capsule" fromto="0 0 0 -0.3922 0 0" size="0.045" material="link_a"/>
          <body name="wrist_1_link" pos="-0.3922 0 0">
            <inertial pos="0 0 0.06665" mass="1.219" diaginertia="0.00229262 0.00229262 0.0009752"/>
            <joint name="wrist_1" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.2" armature="0.05"/>
            <geom name="wrist_1_housing" type="cylinder" fromto="0 0 -0.055 0 0 0.055" size="0.05" material="joint"/>
            <geom name="wrist_1_link_z" type="capsule" fromto="0 0 0 0 0 0.1333" size="0.04" material="link_b"/>
            <body name="wrist_2_link" pos="0 0 0.1333" quat="0.7071067811865476 0.7071067811865476 0 0">
              <inertial pos="0 0 0.04985" mass="1.219" diaginertia="0.00149735 0.00149735 0.0009752"/>
              <joint name="wrist_2" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.2" armature="0.05"/>
              <geom name="wrist_2_housing" type="cylinder" fromto="0 0 -0.055 0 0 0.055" size="0.05" material="joint"/>
              <geom name="wrist_2_link_z" type="capsule" fromto="0 0 0 0 0 0.0997" size="0.04" material="link_a"/>
              <body name="wrist_3_link" pos="0 0 0.0997" quat="0.7071067811865476 -0.7071067811865476 0 0">
                <inertial pos="0 0 0.0498" mass="0.1879" diaginertia="0.000212878 0.000212878 0.000115089"/>
                <joint name="wrist_3" type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586" damping="0.2" armature="0.05"/>
                <geom name="wrist_3_housing" type="cylinder" fromto="0 0 -0.05 0 0 0.05" size="0.045" material="joint"/>
                <geom name="wrist_3_link_z" type="capsule" fromto="0 0 0 0 0 0.0996" size="0.035" material="link_b"/>
                <geom name="flange" type="cylinder" fromto="0 0 0.0896 0 0 0.0996" size="0.04" material="tool"/>
                <site name="ee" pos="0 0 0.0996" size="0.012" rgba="1 0.2 0.2 1"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder_pan" joint="shoulder_pan" gear="1" ctrlrange="-150 150"/>
    <motor name="shoulder_lift" joint="shoulder_lift" gear="1" ctrlrange="-150 150"/>
    <motor name="elbow" joint="elbow" gear="1" ctrlrange="-150 150"/>
    <motor name="wrist_1" joint="wrist_1" gear="1" ctrlrange="-28 28"/>
    <motor name="wrist_2" joint="wrist_2" gear="1" ctrlrange="-28 28"/>
    <motor name="wrist_3" joint="wrist_3" gear="1" ctrlrange="-28 28"/>
  </actuator>

  <custom>
    <numeric name="qprr_qdot_max" data="3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793 3.141592653589793"/>
    <numeric name="qprr_kp" data="800 800 500 150 150 80"/>
    <numeric name="qprr_kd" data="75 85 35 5.5 5 3.6"/>
    <numeric name="qprr_home" data="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </custom>

  <keyframe>
    <key name="home" qpos="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>
</mujoco>
