<!--
  JAKA Zu 7 (6-DoF collaborative arm), built from primitive geoms for MuJoCo / MJX.

  Kinematics follow the vendor's Zu 7 description (every joint axis is the local z axis):
    joint_1 (0, 0, 0.12015)                      range +-6.28
    joint_2 (0, 0, 0)         rpy (pi/2, 0, 0)   range -1.48 .. 4.62
    joint_3 (0.36, 0, 0)                         range -3.05 .. 3.05
    joint_4 (0.30353, 0, -0.11501)               range -1.48 .. 4.62
    joint_5 (0, -0.1135, 0)   rpy (pi/2, 0, 0)   range +-6.28
    joint_6 (0, 0.107, 0)     rpy (-pi/2, 0, 0)  range +-6.28
  Forward kinematics at q = 0 (base frame): joint 2 (0, 0, 0.120), joint 3 (0.36, 0, 0.120),
  joint 4 (0.6635, 0.115, 0.120), flange (0.6635, 0.008, 0.0066).
  The vendor meshes are not redistributable: every link is a capsule (radii of the real arm:
  base 0.075, upper arm 0.06, forearm 0.045-0.05, wrist 0.045 m); link masses are those of a
  ~22 kg cobot (the vendor URDF's masses are wrong).

  Collision bits: arm geoms contype=2 conaffinity=0 (no self-collision, no floor), the tool tip
  additionally contype 4 (it is the only geom that touches the button cap).
-->
<mujoco model="jaka_zu7">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.005" iterations="2" ls_iterations="4" integrator="implicitfast">
    <flag eulerdamp="disable"/>
  </option>

  <visual>
    <global offwidth="960" offheight="720"/>
  </visual>

  <default>
    <default class="zu7">
      <joint axis="0 0 1" damping="1" armature="0.1"/>
      <!-- collision + visual capsules: collide only with geoms of conaffinity bit 2 (obstacle) -->
      <geom type="capsule" contype="2" conaffinity="0" condim="1" material="zu7_white"/>
      <site size="0.01" rgba="1 0.6 0 1" group="4"/>
      <default class="zu7_big">
        <joint armature="0.5" damping="2"/>
        <!-- kp in N m/rad, kv in N m s/rad; forcerange: torque limits of a 7 kg-payload cobot -->
        <position kp="2000" kv="150" forcerange="-200 200"/>
      </default>
      <default class="zu7_elbow">
        <joint armature="0.3" damping="2"/>
        <position kp="1000" kv="60" forcerange="-120 120"/>
      </default>
      <default class="zu7_wrist">
        <joint armature="0.1" damping="1"/>
        <position kp="200" kv="10" forcerange="-40 40"/>
      </default>
      <default class="zu7_visual">
        <geom contype="0" conaffinity="0" mass="0" material="zu7_dark"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="zu7_white" rgba="0.92 0.92 0.92 1" specular="0.3" shininess="0.4"/>
    <material name="zu7_dark" rgba="0.15 0.15 0.17 1" specular="0.3"/>
    <material name="zu7_blue" rgba="0.12 0.35 0.75 1" specular="0.3"/>
  </asset>

  <worldbody>
    <!-- The scene positions the arm by the base body's pos (original scene: z = 0.2). -->
    <body name="base" pos="0 0 0.2" childclass="zu7">
      <geom name="base_geom" type="cylinder" size="0.075 0.045" pos="0 0 0.045"
            contype="0" conaffinity="0" mass="3.86" material="zu7_dark"/>
      <site name="base" pos="0 0 0"/>

      <body name="link1" pos="0 0 0.12015">
        <joint name="joint_1" class="zu7_big" range="-6.28 6.28"/>
        <geom name="link1_column" fromto="0 0 -0.05 0 0 0" size="0.07" mass="3.86"/>

        <body name="link2" quat="0.70710678 0.70710678 0 0">
          <joint name="joint_2" class="zu7_big" range="-1.48 4.62"/>
          <geom name="shoulder" fromto="0 0 -0.065 0 0 0.065" size="0.075" mass="2.5"
                material="zu7_blue"/>
          <geom name="upper_arm" fromto="0 0 0 0.36 0 0" size="0.06" mass="8.42"/>

          <body name="link3" pos="0.36 0 0">
            <joint name="joint_3" class="zu7_elbow" range="-3.05 3.05"/>
            <geom name="elbow" fromto="0 0 0.03 0 0 -0.115" size="0.05" mass="1.5"
                  material="zu7_blue"/>
            <geom name="forearm" fromto="0 0 -0.115 0.30353 0 -0.115" size="0.045" mass="2.72"/>

            <body name="link4" pos="0.30353 0 -0.11501">
              <joint name="joint_4" class="zu7_wrist" range="-1.48 4.62"/>
              <geom name="wrist1" fromto="0 0 0 0 -0.1135 0" size="0.045" mass="1.41"/>

              <body name="link5" pos="0 -0.1135 0" quat="0.70710678 0.70710678 0 0">
                <joint name="joint_5" class="zu7_wrist" range="-6.28 6.28"/>
                <geom name="wrist2" fromto="0 0 0 0 0.06 0" size="0.047" mass="1.61"
                      material="zu7_blue"/>

                <body name="link6" pos="0 0.107 0" quat="0.70710678 -0.70710678 0 0">
                  <joint name="joint_6" class="zu7_wrist" range="-6.28 6.28"/>
                  <geom name="wrist3" fromto="0 0 -0.05 0 0 -0.035" size="0.035" mass="0.3"/>
                  <geom name="flange_disk" class="zu7_visual" type="cylinder" size="0.0315 0.003"
                        pos="0 0 -0.003"/>
                  <!-- tool: a short pusher with a spherical tip (touches the button cap) -->
                  <geom name="tool_shaft" fromto="0 0 0 0 0 0.04" size="0.012" mass="0.07"
                        material="zu7_dark"/>
                  <geom name="tool_tip" type="sphere" pos="0 0 0.04" size="0.02" contype="6"
                        mass="0.05" material="zu7_dark"/>
                  <site name="flange" pos="0 0 0"/>
                  <site name="tool" pos="0 0 0.06"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- position servos; ctrlrange = joint range (the env maps actions onto it) -->
    <position name="act_1" joint="joint_1" class="zu7_big" ctrlrange="-6.28 6.28"/>
    <position name="act_2" joint="joint_2" class="zu7_big" ctrlrange="-1.48 4.62"/>
    <position name="act_3" joint="joint_3" class="zu7_elbow" ctrlrange="-3.05 3.05"/>
    <position name="act_4" joint="joint_4" class="zu7_wrist" ctrlrange="-1.48 4.62"/>
    <position name="act_5" joint="joint_5" class="zu7_wrist" ctrlrange="-6.28 6.28"/>
    <position name="act_6" joint="joint_6" class="zu7_wrist" ctrlrange="-6.28 6.28"/>
  </actuator>
</mujoco>
