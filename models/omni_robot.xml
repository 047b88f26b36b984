<!--
  omniq: a three-omniwheel ("kiwi drive") mobile robot on a flat floor.

  Physical parameters (see models/README.md for the reasoning and the measurements):
    chassis radius r .......... 0.15 m  (the paper's robot radius r; fuzzy distance sets are in units of r)
    total mass ................ ~2.6 kg (chassis 2.0 kg, 3 wheels x (0.12 kg hub + 20 x 0.004 kg rollers))
    wheels .................... 3, at 90, 210 and 330 deg around the chassis centre, 0.13 m from it
    wheel radius .............. 0.04 m  (roller centre 0.03 m from the axle + roller radius 0.01 m)
    rollers ................... 2 staggered rows x 10 passive spheres (r = 0.01 m) per wheel, on hinges
                                tangent to the wheel circle, so the wheel rolls one way and slides freely
                                the other only through real roller-floor contact
    wheel hinge axes .......... point from each wheel towards the chassis centre (the sign convention of
                                the closed-form kiwi formula w_i = (-sin b_i vx + cos b_i vy + L wz) / R)
    wheel actuators ........... velocity servos, kv 1 N*m*s/rad, ctrl +-25 rad/s (1 m/s at the rim),
                                torque +-1.5 N*m
    timestep .................. 0.004 s, implicitfast integrator, elliptic friction cones
    solver .................... PGS, tolerance 1e-4: about 1.6x the reference's simulated seconds per
                                second and the same drives at the study's speeds (models/README.md)
  Contacts: no geom has contype or conaffinity bits; the <contact> section lists every contact the
  robot can make (the floor with each of the 60 rollers, the chassis and the battery), with the
  solref and friction MuJoCo's geom mixing gave them before, so no broadphase runs (3 to 6 roller
  contacts at a time). The model before these settings: reference/omni_robot-2026-12.xml.
  The target marker is a mocap body without collision; the task moves it.
-->
<mujoco model="omni_robot">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" cone="elliptic" solver="PGS" tolerance="1e-4"/>

  <custom>
    <!-- Effective rolling radius used by the IK layer. Geometrically the rim is 0.04 m, but the
         chassis sinks 0.5 mm into the soft roller-floor contact and sphere rollers ride 0.3 % low
         between roller centres; 0.0395 m is what driving 1 m in each direction measures
         (models/README.md). Remove it and the IK falls back to the geometric radius. -->
    <numeric name="rolling_radius" data="0.0395"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="120" elevation="-30"/>
    <quality shadowsize="1024"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77" mark="edge" markrgb="0.55 0.57 0.6"/>
    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
    <material name="chassis" rgba="0.16 0.34 0.62 1"/>
    <material name="deck" rgba="0.85 0.86 0.88 1"/>
    <material name="hub" rgba="0.25 0.25 0.27 1"/>
    <material name="roller" rgba="0.08 0.08 0.08 1"/>
    <material name="heading" rgba="0.95 0.55 0.1 1"/>
    <material name="target" rgba="0.9 0.15 0.15 0.9"/>
    <material name="arena" rgba="0.3 0.3 0.3 1"/>
  </asset>

  <default>
    <!-- Every contact pair (the <contact> list below): what MuJoCo's geom mixing gave these contacts
         before they were listed. solref is the mean of a roller's 0.005 and the floor's 0.02 (a pair
         does not mix; without this it would take 0.02), friction the larger of each component. -->
    <pair condim="3" friction="1 1 0.005 0.0001 0.0001" solref="0.0125 1"/>
    <default class="omni">
      <geom contype="0" conaffinity="0" condim="3" friction="1 0.005 0.0001" solref="0.005 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 0 1" damping="0.0005" armature="0.0001"/>
        <geom type="cylinder" size="0.022 0.008" material="hub" mass="0.12" contype="0"
              conaffinity="0" group="2"/>
      </default>
      <default class="roller">
        <joint type="hinge" axis="0 1 0" damping="0.00002" armature="0.00001"/>
        <geom type="sphere" size="0.01" mass="0.004" material="roller" group="1"/>
      </default>
      <default class="wheel_motor">
        <velocity kv="1" ctrlrange="-25 25" forcerange="-1.5 1.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"
           castshadow="false"/>
    <geom name="floor" type="plane" size="6 6 0.05" material="floor" contype="0" conaffinity="0"
          condim="3" friction="1 0.005 0.0001"/>
    <!-- outline of the 4 m x 4 m test arena, drawn only -->
    <geom name="arena_north" type="box" pos="0 2 0.001" size="2 0.01 0.001" material="arena"
          contype="0" conaffinity="0"/>
    <geom name="arena_south" type="box" pos="0 -2 0.001" size="2 0.01 0.001" material="arena"
          contype="0" conaffinity="0"/>
    <geom name="arena_east" type="box" pos="2 0 0.001" size="0.01 2 0.001" material="arena"
          contype="0" conaffinity="0"/>
    <geom name="arena_west" type="box" pos="-2 0 0.001" size="0.01 2 0.001" material="arena"
          contype="0" conaffinity="0"/>
    <camera name="top" pos="0 0 7.5" xyaxes="1 0 0 0 1 0" fovy="40"/>

    <body name="target" mocap="true" pos="1 0 0">
      <geom name="target_disc" type="cylinder" size="0.06 0.002" pos="0 0 0.002"
            material="target" contype="0" conaffinity="0"/>
      <geom name="target_pole" type="cylinder" size="0.008 0.12" pos="0 0 0.12"
            material="target" contype="0" conaffinity="0"/>
      <site name="target" pos="0 0 0" size="0.01"/>
    </body>

    <!-- The chassis frame sits at axle height: the wheels' axles are in its x-y plane. -->
    <body name="base" pos="0 0 0.0405" childclass="omni">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="-0.75 -0.6 0.45" xyaxes="0.625 -0.781 0 0.300 0.240 0.924"/>
      <site name="base" pos="0 0 0" size="0.01"/>
      <site name="imu" pos="0 0 0.06" size="0.01"/>
      <geom name="chassis" type="cylinder" size="0.15 0.015" pos="0 0 0.06" mass="1.6"
            material="chassis"/>
      <geom name="deck" class="visual" type="cylinder" size="0.12 0.004" pos="0 0 0.078"
            material="deck"/>
      <geom name="heading" class="visual" type="box" size="0.05 0.012 0.005" pos="0.075 0 0.082"
            material="heading"/>
      <geom name="battery" type="box" size="0.05 0.035 0.015" pos="0 0 0.03" mass="0.4"
            material="hub"/>

      <!-- Wheel k at angle b_k: position L (cos b_k, sin b_k, 0), axle (z axis) towards the centre. -->
      <body name="wheel_1" pos="0 0.13 0" zaxis="0 -1 0">
        <joint name="wheel_1" class="wheel"/>
        <geom name="wheel_1_hub" class="wheel"/>
        <replicate count="10" euler="0 0 36" sep="_a">
          <body name="wheel_1_roller" pos="0.03 0 0.006">
            <joint name="wheel_1_roller" class="roller"/>
            <geom name="wheel_1_roller" class="roller"/>
          </body>
        </replicate>
        <replicate count="10" euler="0 0 36" sep="_b">
          <body name="wheel_1_roller" pos="0.0285317 0.0092705 -0.006">
            <joint name="wheel_1_roller" class="roller" axis="-0.3090170 0.9510565 0"/>
            <geom name="wheel_1_roller" class="roller"/>
          </body>
        </replicate>
      </body>
      <body name="wheel_2" pos="-0.1125833 -0.065 0" zaxis="0.8660254 0.5 0">
        <joint name="wheel_2" class="wheel"/>
        <geom name="wheel_2_hub" class="wheel"/>
        <replicate count="10" euler="0 0 36" sep="_a">
          <body name="wheel_2_roller" pos="0.03 0 0.006">
            <joint name="wheel_2_roller" class="roller"/>
            <geom name="wheel_2_roller" class="roller"/>
          </body>
        </replicate>
        <replicate count="10" euler="0 0 36" sep="_b">
          <body name="wheel_2_roller" pos="0.0285317 0.0092705 -0.006">
            <joint name="wheel_2_roller" class="roller" axis="-0.3090170 0.9510565 0"/>
            <geom name="wheel_2_roller" class="roller"/>
          </body>
        </replicate>
      </body>
      <body name="wheel_3" pos="0.1125833 -0.065 0" zaxis="-0.8660254 0.5 0">
        <joint name="wheel_3" class="wheel"/>
        <geom name="wheel_3_hub" class="wheel"/>
        <replicate count="10" euler="0 0 36" sep="_a">
          <body name="wheel_3_roller" pos="0.03 0 0.006">
            <joint name="wheel_3_roller" class="roller"/>
            <geom name="wheel_3_roller" class="roller"/>
          </body>
        </replicate>
        <replicate count="10" euler="0 0 36" sep="_b">
          <body name="wheel_3_roller" pos="0.0285317 0.0092705 -0.006">
            <joint name="wheel_3_roller" class="roller" axis="-0.3090170 0.9510565 0"/>
            <geom name="wheel_3_roller" class="roller"/>
          </body>
        </replicate>
      </body>
    </body>
  </worldbody>

  <!-- Every contact the robot can make, listed: the floor with the chassis, the battery and each of the
       60 rollers. No geom has contype or conaffinity, so MuJoCo runs no broadphase. -->
  <contact>
    <pair geom1="floor" geom2="chassis"/>
    <pair geom1="floor" geom2="battery"/>
    <pair geom1="floor" geom2="wheel_1_roller_a00"/>
    <pair geom1="floor" geom2="wheel_1_roller_a01"/>
    <pair geom1="floor" geom2="wheel_1_roller_a02"/>
    <pair geom1="floor" geom2="wheel_1_roller_a03"/>
    <pair geom1="floor" geom2="wheel_1_roller_a04"/>
    <pair geom1="floor" geom2="wheel_1_roller_a05"/>
    <pair geom1="floor" geom2="wheel_1_roller_a06"/>
    <pair geom1="floor" geom2="wheel_1_roller_a07"/>
    <pair geom1="floor" geom2="wheel_1_roller_a08"/>
    <pair geom1="floor" geom2="wheel_1_roller_a09"/>
    <pair geom1="floor" geom2="wheel_1_roller_b00"/>
    <pair geom1="floor" geom2="wheel_1_roller_b01"/>
    <pair geom1="floor" geom2="wheel_1_roller_b02"/>
    <pair geom1="floor" geom2="wheel_1_roller_b03"/>
    <pair geom1="floor" geom2="wheel_1_roller_b04"/>
    <pair geom1="floor" geom2="wheel_1_roller_b05"/>
    <pair geom1="floor" geom2="wheel_1_roller_b06"/>
    <pair geom1="floor" geom2="wheel_1_roller_b07"/>
    <pair geom1="floor" geom2="wheel_1_roller_b08"/>
    <pair geom1="floor" geom2="wheel_1_roller_b09"/>
    <pair geom1="floor" geom2="wheel_2_roller_a00"/>
    <pair geom1="floor" geom2="wheel_2_roller_a01"/>
    <pair geom1="floor" geom2="wheel_2_roller_a02"/>
    <pair geom1="floor" geom2="wheel_2_roller_a03"/>
    <pair geom1="floor" geom2="wheel_2_roller_a04"/>
    <pair geom1="floor" geom2="wheel_2_roller_a05"/>
    <pair geom1="floor" geom2="wheel_2_roller_a06"/>
    <pair geom1="floor" geom2="wheel_2_roller_a07"/>
    <pair geom1="floor" geom2="wheel_2_roller_a08"/>
    <pair geom1="floor" geom2="wheel_2_roller_a09"/>
    <pair geom1="floor" geom2="wheel_2_roller_b00"/>
    <pair geom1="floor" geom2="wheel_2_roller_b01"/>
    <pair geom1="floor" geom2="wheel_2_roller_b02"/>
    <pair geom1="floor" geom2="wheel_2_roller_b03"/>
    <pair geom1="floor" geom2="wheel_2_roller_b04"/>
    <pair geom1="floor" geom2="wheel_2_roller_b05"/>
    <pair geom1="floor" geom2="wheel_2_roller_b06"/>
    <pair geom1="floor" geom2="wheel_2_roller_b07"/>
    <pair geom1="floor" geom2="wheel_2_roller_b08"/>
    <pair geom1="floor" geom2="wheel_2_roller_b09"/>
    <pair geom1="floor" geom2="wheel_3_roller_a00"/>
    <pair geom1="floor" geom2="wheel_3_roller_a01"/>
    <pair geom1="floor" geom2="wheel_3_roller_a02"/>
    <pair geom1="floor" geom2="wheel_3_roller_a03"/>
    <pair geom1="floor" geom2="wheel_3_roller_a04"/>
    <pair geom1="floor" geom2="wheel_3_roller_a05"/>
    <pair geom1="floor" geom2="wheel_3_roller_a06"/>
    <pair geom1="floor" geom2="wheel_3_roller_a07"/>
    <pair geom1="floor" geom2="wheel_3_roller_a08"/>
    <pair geom1="floor" geom2="wheel_3_roller_a09"/>
    <pair geom1="floor" geom2="wheel_3_roller_b00"/>
    <pair geom1="floor" geom2="wheel_3_roller_b01"/>
    <pair geom1="floor" geom2="wheel_3_roller_b02"/>
    <pair geom1="floor" geom2="wheel_3_roller_b03"/>
    <pair geom1="floor" geom2="wheel_3_roller_b04"/>
    <pair geom1="floor" geom2="wheel_3_roller_b05"/>
    <pair geom1="floor" geom2="wheel_3_roller_b06"/>
    <pair geom1="floor" geom2="wheel_3_roller_b07"/>
    <pair geom1="floor" geom2="wheel_3_roller_b08"/>
    <pair geom1="floor" geom2="wheel_3_roller_b09"/>
  </contact>

  <actuator>
    <velocity name="wheel_1" class="wheel_motor" joint="wheel_1"/>
    <velocity name="wheel_2" class="wheel_motor" joint="wheel_2"/>
    <velocity name="wheel_3" class="wheel_motor" joint="wheel_3"/>
  </actuator>

  <sensor>
    <framequat name="base_quat" objtype="site" objname="imu"/>
    <gyro name="base_gyro" site="imu"/>
    <velocimeter name="base_velocity" site="imu"/>
  </sensor>
</mujoco>
