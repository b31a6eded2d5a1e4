<!--
InMoov reach scene: the robot (inmoov.xml), a floor, lights, a fixed camera and the tomato target.

The tomato is a mocap body (radius 0.035 m) at the top tomato of the original task's plant,
world (0.20, 0.35, 1.45): in front of the robot, on the right-arm side. The env moves it at
reset (mocap_pos). The only collision candidate of the whole model is the explicit
fingertip-tomato pair below (frictionless, one contact point at most).
-->
<mujoco model="inmoov reach scene">
  <include file="inmoov.xml"/>

  <statistic center="0.1 0.1 1.3" extent="1.4"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.25 0.25 0.25" specular="0.1 0.1 0.1"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="120" elevation="-20" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="tomato" rgba="0.85 0.12 0.06 1" specular="0.5" shininess="0.6"/>
    <material name="stalk" rgba="0.2 0.5 0.1 1"/>
  </asset>

  <custom>
    <!-- MJX contact caps: one candidate geom pair, one contact point -->
    <numeric name="max_geom_pairs" data="1"/>
    <numeric name="max_contact_points" data="1"/>
  </custom>

  <worldbody>
    <light name="key" pos="1.5 2.5 3.5" dir="-0.4 -0.6 -0.7" directional="true" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light name="fill" pos="-2 1 3" dir="0.5 -0.2 -0.8" directional="true" diffuse="0.25 0.25 0.25" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="0" conaffinity="0"/>
    <!-- fixed cameras: front-right three-quarter view (docs/images/inmoov.png) and straight front -->
    <camera name="front_right" pos="1.3 1.6 1.85" xyaxes="-0.7682 0.6402 0 -0.1588 -0.1906 0.9687" fovy="45"/>
    <camera name="front" pos="0 2.6 1.6" xyaxes="-1 0 0 0 -0.0957 0.9954" fovy="45"/>
    <body name="tomato" mocap="true" pos="0.2 0.35 1.45">
      <geom name="tomato" type="sphere" size="0.035" material="tomato" contype="0" conaffinity="0"/>
      <geom name="stalk" type="capsule" fromto="0 0 0.03 0 0 0.06" size="0.004" material="stalk" contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <contact>
    <!-- the only contact of the task: right index fingertip against the tomato -->
    <pair name="tip_tomato" geom1="right_index_tip_geom" geom2="tomato" condim="1"/>
  </contact>
</mujoco>
