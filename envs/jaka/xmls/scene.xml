<!--
  Press-the-button scene of the JAKA Zu 7 (after the original PyBullet task): the arm on a 0.2 m
  pedestal, a pressable button on the floor and a vertical capsule obstacle sliding along x.
  The obstacle is a mocap body: the env places it at reset and moves it every step. The button is
  a static body whose position the env sets per episode in the MJX model's body_pos (MJX does not
  carry a mocap body's children along with it, and the cap is a child on a sprung slide joint).

  Contact candidates (MJX-fast): arm geoms contype=2, obstacle conaffinity=2 -> arm-obstacle pairs;
  tool tip contype=4|2, button cap conaffinity=4 -> the tool-button pair. Everything else
  (floor, pedestal, button base, visual geoms) has contype=conaffinity=0; the env's
  floor_collision=True (default) sets the floor's conaffinity to 2 -> arm-floor pairs too.
-->
<mujoco model="jaka_zu7_press_button">
  <include file="jaka_zu7.xml"/>

  <statistic center="0.1 0.25 0.2" extent="1.0"/>

  <custom>
    <!-- MJX contact cap: keep the 6 deepest of the ~12 candidate contacts -->
    <numeric name="max_contact_points" data="6"/>
  </custom>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="120" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
             height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5"
              reflectance="0.08"/>
    <material name="pedestal" rgba="0.35 0.35 0.38 1"/>
    <material name="button_base" rgba="0.2 0.2 0.2 1"/>
    <material name="button_cap" rgba="0.9 0.1 0.1 1"/>
    <material name="obstacle" rgba="0.95 0.75 0.1 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <light pos="1 -1 2.5" dir="-0.4 0.4 -1" diffuse="0.4 0.4 0.4"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane"
          contype="0" conaffinity="0"/>
    <geom name="pedestal" type="box" size="0.12 0.12 0.1" pos="0 0 0.1" material="pedestal"
          contype="0" conaffinity="0"/>

    <!-- fixed camera for rendered pictures -->
    <camera name="overview" pos="1.23 -0.685 1.115" xyaxes="0.604 0.797 0 -0.353 0.268 0.896"/>
    <camera name="top" pos="0 0.25 2.2" xyaxes="1 0 0 0 1 0"/>

    <!-- button: disk r 0.10, pressable cap r 0.09 with 0.01 m travel (a sprung slide joint) -->
    <body name="button" pos="-0.1 0.45 0">
      <geom name="button_base" type="cylinder" size="0.1 0.01" pos="0 0 0.01"
            material="button_base" contype="0" conaffinity="0"/>
      <body name="button_cap" pos="0 0 0.03">
        <joint name="button_press" type="slide" axis="0 0 1" range="-0.01 0" stiffness="1000"
               damping="10" armature="0.2" solreflimit="0.01 1" solimplimit="0.95 0.99 0.001"/>
        <geom name="button_cap_visual" type="cylinder" size="0.09 0.01" material="button_cap"
              contype="0" conaffinity="0" mass="0"/>
        <!-- collision proxy of the cap: a box inscribed in the disk (MJX collides box-sphere) -->
        <geom name="button_cap" type="box" size="0.0636 0.0636 0.01" contype="0" conaffinity="4"
              solref="0.01 1" solimp="0.95 0.99 0.001"
              condim="1" mass="0.02" group="3" rgba="0 0 0 0"/>
        <site name="button" pos="0 0 0.01" size="0.01" rgba="1 1 1 1" group="4"/>
      </body>
    </body>

    <!-- obstacle: vertical capsule r 0.09, 0.6 m tall (stands on the floor), moved along x -->
    <body name="obstacle" mocap="true" pos="0.3 0.4 0.3">
      <geom name="obstacle" type="capsule" fromto="0 0 -0.21 0 0 0.21" size="0.09"
            material="obstacle" contype="0" conaffinity="2" condim="1"/>
    </body>
  </worldbody>
</mujoco>
