<!--
  Unitree A1 quadruped, written for phydrl-bench from the published A1 figures
  (METHOD.md section 5); no mesh or file from elsewhere is used.

  Geometry (metres): trunk box 0.267 x 0.194 x 0.114; abduction (hip) joints at
  (+-0.183, +-0.047, 0) from the trunk centre; thigh joint 0.08505 further out
  laterally; thigh and calf 0.2 each; foot spheres of radius 0.02 at the calf ends.
  Masses (kg): trunk 4.713, hip 0.696, thigh 1.013, calf 0.226 (foot included);
  total 4.713 + 4 * 1.935 = 12.453. Inertias are diagonal and close to Unitree's.

  Joints, per leg (FR, FL, RR, RL), in actuator order:
    <leg>_hip_joint    abduction about x,  range +-0.8029 rad
    <leg>_thigh_joint  hip pitch about y,  range -1.0472 .. 4.1888 rad
    <leg>_calf_joint   knee pitch about y, range -2.6965 .. -0.9163 rad
  With thigh 0.9 and calf -1.8 the foot is straight below the thigh joint and the
  trunk stands 0.269 m high. Every motor is a torque motor limited to +-33.5 N m
  (ctrlrange); the plant scales actuator gear by its motor_strength parameter.

  Contacts: only the feet and the trunk touch the floor (contype 1 / conaffinity 0
  against the floor's conaffinity 1); the legs carry no collision geometry. MuJoCo
  uses the larger sliding friction of two touching geoms; the plant writes the
  scenario's friction into the floor and all four feet alike, so that value is the
  one in force (no priority attribute is used).
-->
<mujoco model="a1">
  <compiler angle="radian" autolimits="true"/>
  <!-- 1 kHz physics; the controller runs at 500 Hz over it. -->
  <option timestep="0.001" integrator="Euler" cone="pyramidal"/>

  <default>
    <!-- armature: reflected rotor inertia of the geared motors; small viscous damping. -->
    <joint type="hinge" armature="0.01" damping="0.05" limited="true"/>
    <motor ctrlrange="-33.5 33.5" ctrllimited="true"/>
    <geom contype="0" conaffinity="0" rgba="0.25 0.25 0.28 1"/>
    <default class="foot">
      <geom type="sphere" size="0.02" contype="1" conaffinity="0" condim="3"
            friction="0.8 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.55 0.6 0.65" rgb2="0.45 0.5 0.55"/>
    <material name="grid" texture="grid" texrepeat="4 4" texuniform="true"/>
    <texture name="sky" type="skybox" builtin="gradient" width="256" height="256"
             rgb1="0.6 0.75 0.9" rgb2="0.1 0.15 0.25"/>
  </asset>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="1" condim="3" friction="0.8 0.005 0.0001"/>

    <body name="trunk" pos="0 0 0.269">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0 -1.2 0.35" xyaxes="1 0 0 0 0.3 1"/>
      <inertial pos="0 0 0" mass="4.713" diaginertia="0.0159 0.0378 0.0457"/>
      <geom name="trunk" type="box" size="0.1335 0.097 0.057" contype="1"
            rgba="0.8 0.55 0.15 1"/>

      <!-- Front right leg. -->
      <body name="FR_hip" pos="0.183 -0.047 0">
        <inertial pos="0 0 0" mass="0.696" diaginertia="0.00047 0.00081 0.00055"/>
        <joint name="FR_hip_joint" axis="1 0 0" range="-0.8029 0.8029"/>
        <geom type="cylinder" size="0.046 0.02" quat="0.7071068 0.7071068 0 0"/>
        <body name="FR_thigh" pos="0 -0.08505 0">
          <inertial pos="0 0.02 -0.027" mass="1.013" diaginertia="0.0055 0.0051 0.0014"/>
          <joint name="FR_thigh_joint" axis="0 1 0" range="-1.0472 4.1888"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/>
          <body name="FR_calf" pos="0 0 -0.2">
            <inertial pos="0 0 -0.12" mass="0.226" diaginertia="0.0010 0.0010 0.00003"/>
            <joint name="FR_calf_joint" axis="0 1 0" range="-2.6965 -0.9163"/>
            <geom type="capsule" size="0.013" fromto="0 0 0 0 0 -0.2"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- Front left leg. -->
      <body name="FL_hip" pos="0.183 0.047 0">
        <inertial pos="0 0 0" mass="0.696" diaginertia="0.00047 0.00081 0.00055"/>
        <joint name="FL_hip_joint" axis="1 0 0" range="-0.8029 0.8029"/>
        <geom type="cylinder" size="0.046 0.02" quat="0.7071068 0.7071068 0 0"/>
        <body name="FL_thigh" pos="0 0.08505 0">
          <inertial pos="0 -0.02 -0.027" mass="1.013" diaginertia="0.0055 0.0051 0.0014"/>
          <joint name="FL_thigh_joint" axis="0 1 0" range="-1.0472 4.1888"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/>
          <body name="FL_calf" pos="0 0 -0.2">
            <inertial pos="0 0 -0.12" mass="0.226" diaginertia="0.0010 0.0010 0.00003"/>
            <joint name="FL_calf_joint" axis="0 1 0" range="-2.6965 -0.9163"/>
            <geom type="capsule" size="0.013" fromto="0 0 0 0 0 -0.2"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- Rear right leg. -->
      <body name="RR_hip" pos="-0.183 -0.047 0">
        <inertial pos="0 0 0" mass="0.696" diaginertia="0.00047 0.00081 0.00055"/>
        <joint name="RR_hip_joint" axis="1 0 0" range="-0.8029 0.8029"/>
        <geom type="cylinder" size="0.046 0.02" quat="0.7071068 0.7071068 0 0"/>
        <body name="RR_thigh" pos="0 -0.08505 0">
          <inertial pos="0 0.02 -0.027" mass="1.013" diaginertia="0.0055 0.0051 0.0014"/>
          <joint name="RR_thigh_joint" axis="0 1 0" range="-1.0472 4.1888"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/>
          <body name="RR_calf" pos="0 0 -0.2">
            <inertial pos="0 0 -0.12" mass="0.226" diaginertia="0.0010 0.0010 0.00003"/>
            <joint name="RR_calf_joint" axis="0 1 0" range="-2.6965 -0.9163"/>
            <geom type="capsule" size="0.013" fromto="0 0 0 0 0 -0.2"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>

      <!-- Rear left leg. -->
      <body name="RL_hip" pos="-0.183 0.047 0">
        <inertial pos="0 0 0" mass="0.696" diaginertia="0.00047 0.00081 0.00055"/>
        <joint name="RL_hip_joint" axis="1 0 0" range="-0.8029 0.8029"/>
        <geom type="cylinder" size="0.046 0.02" quat="0.7071068 0.7071068 0 0"/>
        <body name="RL_thigh" pos="0 0.08505 0">
          <inertial pos="0 -0.02 -0.027" mass="1.013" diaginertia="0.0055 0.0051 0.0014"/>
          <joint name="RL_thigh_joint" axis="0 1 0" range="-1.0472 4.1888"/>
          <geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/>
          <body name="RL_calf" pos="0 0 -0.2">
            <inertial pos="0 0 -0.12" mass="0.226" diaginertia="0.0010 0.0010 0.00003"/>
            <joint name="RL_calf_joint" axis="0 1 0" range="-2.6965 -0.9163"/>
            <geom type="capsule" size="0.013" fromto="0 0 0 0 0 -0.2"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.2"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FR_hip" joint="FR_hip_joint"/>
    <motor name="FR_thigh" joint="FR_thigh_joint"/>
    <motor name="FR_calf" joint="FR_calf_joint"/>
    <motor name="FL_hip" joint="FL_hip_joint"/>
    <motor name="FL_thigh" joint="FL_thigh_joint"/>
    <motor name="FL_calf" joint="FL_calf_joint"/>
    <motor name="RR_hip" joint="RR_hip_joint"/>
    <motor name="RR_thigh" joint="RR_thigh_joint"/>
    <motor name="RR_calf" joint="RR_calf_joint"/>
    <motor name="RL_hip" joint="RL_hip_joint"/>
    <motor name="RL_thigh" joint="RL_thigh_joint"/>
    <motor name="RL_calf" joint="RL_calf_joint"/>
  </actuator>

  <keyframe>
    <!-- Standing: thigh 0.9, calf -1.8, feet under the thigh joints on the floor. -->
    <key name="stand" qpos="0 0 0.269 1 0 0 0
                             0 0.9 -1.8  0 0.9 -1.8  0 0.9 -1.8  0 0.9 -1.8"/>
  </keyframe>
</mujoco>
