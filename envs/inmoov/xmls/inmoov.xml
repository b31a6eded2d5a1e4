<!--
InMoov upper body on its pedestal, built from primitive geoms for MuJoCo / MJX (demoppo-jax).

Kinematics follow ROBOTS.md (the project's shared robot notes) and the joint origins, rpy and
axes of the original InMoov model of the paper's PyBullet task (87 links, 53 revolute joints;
github.com/kubi-lxd/RL-InmoovRobot, urdf_robot/inmoov_colmass.urdf).
Its meshes are not redistributable, so every part is a capsule, sphere or box sized after the
real robot. Conventions:
  * the robot faces +y, z is up, its right side is +x; at q = 0 the arms stretch out sideways;
  * euler="r p y" is the URDF rpy (compiler eulerseq="XYZ": extrinsic x, y, z = Rz Ry Rx);
  * arm links extend along their local -z axis, as in the original model;
  * fingers: origins, rpy and axes of the original model; tip lengths of the distal phalanges
    (not given there) are assumed: 0.030 m (thumb, index, middle), 0.025 (ring), 0.020 (pinky);
  * finger flexion ranges: the original file contradicts its own mimic couplings for thumb1,
    middle1, ring3, ring4, pinky3 and pinky4 (e.g. ring3 mimics ring with multiplier +1 but
    had range 0..1.57 while ring has -1.57..0); these six are set to -1.57..0 here, so every
    flexion joint curls its finger towards the palm (the hand's local +y side);
  * the left arm and hand are an exact x-mirror of the right ones (ROBOTS.md: "the left side
    mirrors x"; the original file's left arm is not a mirror and had the elbow range reversed),
    with the arm joint axes listed in ROBOTS.md; the left finger axes are the mirror images of
    the right ones, so both hands flex the same (mirrored) way;
  * servo torque limits (forcerange) are plausible hobby-servo values; they also keep the
    explicit Euler integration stable under random full-range position targets;
  * masses: plausible values (the original used a dummy 1 kg per link): torso 5 kg, head 1.5,
    upper arm 0.8, forearm 0.6, hand 0.3, phalanges 0.01-0.02 kg;
  * the pedestal (base disk, pole, lower stomach) is static and has no mass.

MJX: all geoms have contype = conaffinity = 0 (no collision); the scene adds at most one
explicit fingertip-tomato contact pair. Position servos with ctrlrange inherited from the joint
range (inheritrange="1"), armature 0.01-0.1, damping 0.5-2; Newton solver with 1 iteration and
4 line-search steps, eulerdamp disabled; nv = 53 < 60, so the dense Jacobian is used.
-->
<mujoco model="inmoov">
  <compiler angle="radian" autolimits="true" eulerseq="XYZ"/>

  <option timestep="0.005" integrator="Euler" iterations="1" ls_iterations="4" jacobian="dense">
    <flag eulerdamp="disable"/>
  </option>

  <asset>
    <material name="cover" rgba="0.9 0.9 0.88 1" specular="0.3" shininess="0.3"/>
    <material name="frame" rgba="0.28 0.28 0.3 1" specular="0.2"/>
    <material name="pedestal" rgba="0.08 0.08 0.08 1"/>
    <material name="eye" rgba="0.95 0.95 0.95 1" specular="0.6" shininess="0.8"/>
    <material name="iris" rgba="0.25 0.41 0.88 1"/>
  </asset>

  <default>
    <default class="inmoov">
      <geom type="capsule" contype="0" conaffinity="0" material="cover"/>
      <joint type="hinge" damping="1" armature="0.05"/>
      <position kp="50"/>
      <default class="cover"><geom material="cover"/></default>
      <default class="frame"><geom material="frame"/></default>
      <default class="pedestal"><geom material="pedestal"/></default>
      <default class="eye"><geom material="eye"/></default>
      <default class="iris"><geom material="iris"/></default>
      <!-- servo classes: kp in N m / rad; joint damping in N m s / rad; armature in kg m^2 -->
      <default class="waist">
        <joint damping="2" armature="0.1"/>
        <position kp="300" forcerange="-60 60"/>
      </default>
      <default class="shoulder">
        <joint damping="2" armature="0.1"/>
        <position kp="200" forcerange="-30 30"/>
      </default>
      <default class="elbow">
        <joint damping="1.5" armature="0.05"/>
        <position kp="100" forcerange="-15 15"/>
      </default>
      <default class="wrist">
        <joint damping="0.5" armature="0.02"/>
        <position kp="50" forcerange="-3 3"/>
      </default>
      <default class="head">
        <joint damping="1" armature="0.05"/>
        <position kp="20" forcerange="-5 5"/>
      </default>
      <default class="face">
        <joint damping="0.5" armature="0.01"/>
        <position kp="5" forcerange="-0.5 0.5"/>
      </default>
      <default class="finger">
        <joint damping="0.5" armature="0.01"/>
        <geom material="frame"/>
        <position kp="10" forcerange="-1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="inmoov" childclass="inmoov">
      <!-- pedestal (static): base disk r 0.26 m, pole up to z ~ 1.05 m, lower stomach -->
      <geom name="base_disk" class="pedestal" type="cylinder" pos="0 0 0.055" size="0.26 0.055" mass="0"/>
      <geom name="pole" class="pedestal" fromto="0 0 0.11 0 0 1.05" size="0.0254" mass="0"/>
      <geom name="mid_stomach" class="frame" type="box" pos="0 0 1.1" size="0.09 0.06 0.052" mass="0"/>
      <body name="top_stomach" pos="0 0 1.152">
        <joint name="waist_rotate" class="waist" axis="0 0 1" range="-1.2217 1.2217"/>
        <geom name="top_stomach" class="frame" type="box" pos="0 0 0.05" size="0.11 0.07 0.05" mass="2"/>
        <body name="torso" pos="0 0 0.11">
          <joint name="waist_lean" class="waist" axis="0 1 0" range="-0.5236 0.5236"/>
          <!-- torso 0.31 x 0.10 x 0.52 m: chest + belly boxes, chest plate in front -->
          <geom name="chest" class="cover" type="box" pos="0 0 0.31" size="0.155 0.05 0.15" mass="3.2"/>
          <geom name="belly" class="cover" type="box" pos="0 0 0.08" size="0.115 0.05 0.08" mass="1.3"/>
          <geom name="chestplate" class="frame" type="box" pos="0 0.055 0.33" size="0.12 0.012 0.1" mass="0.5"/>
          <!-- head: origins from the original model; head_tilt is (-0.001, -0.0315, 0.4551) from the torso -->
          <body name="head_tilt" pos="-0.001 -0.0315 0.4551">
            <joint name="head_tilt" class="head" axis="0 1 0" range="-1.57 1.57"/>
            <geom name="neck" class="frame" fromto="0 0 -0.06 0 0 0.02" size="0.03" mass="0.15"/>
            <body name="head_base">
              <joint name="head_updown" class="head" axis="-1 0 0" range="-1.57 1.57"/>
              <inertial pos="0 0 0.01" mass="0.05" diaginertia="2e-5 2e-5 2e-5"/>
              <body name="head" pos="0 0 0.0245">
                <joint name="head_leftright" class="head" axis="0 0 1" range="-1.5708 1.5708"/>
                <!-- skull 0.145 x 0.22 x 0.18 m (top of skull at z ~ 1.89 m), face plane at y ~ +0.075 -->
                <geom name="cranium" class="cover" type="box" pos="-0.001 -0.0035 0.0834" size="0.0725 0.11 0.065" mass="1.2"/>
                <geom name="skull_back" class="cover" type="box" pos="-0.001 -0.055 0.0" size="0.065 0.058 0.03" mass="0.2"/>
                <body name="jaw" pos="-0.001 0.0375 0.0437" euler="0.085 0 3.141593">
                  <joint name="jaw" class="face" axis="1 0 0" range="0 0.15"/>
                  <geom name="jaw" class="cover" type="box" pos="0 -0.04 -0.038" size="0.055 0.046 0.018" mass="0.1"/>
                </body>
                <!-- eye support at the face frame: skull (-0.001, 0.044, -0.0245) + face (0, 0.0637, 0.079) -->
                <body name="eyesupport" pos="-0.001 0.1077 0.0545">
                  <joint name="eyes_updown" class="face" axis="1 0 0" range="-0.45 0.45"/>
                  <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
                  <body name="right_eye" pos="0.033 0 -0.0036">
                    <joint name="eye_leftright" class="face" axis="0 0 1" range="-0.45 0.45"/>
                    <geom class="eye" type="sphere" pos="0 0.003 0" size="0.014" mass="0.005"/>
                    <geom class="iris" type="sphere" pos="0 0.0125 0" size="0.0065" mass="0.001"/>
                  </body>
                  <body name="left_eye" pos="-0.033 0 -0.0036">
                    <joint name="left_eye_leftright" class="face" axis="0 0 1" range="-0.45 0.45"/>
                    <geom class="eye" type="sphere" pos="0 0.003 0" size="0.014" mass="0.005"/>
                    <geom class="iris" type="sphere" pos="0 0.0125 0" size="0.0065" mass="0.001"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <!-- right arm: joint origins and rpy from ROBOTS.md / the original model -->
          <!-- shoulder_side: ROBOTS.md origin/rpy; at q = 0 the local -z axis points along world +x (T-pose) -->
          <body name="right_shoulder_base" pos="0.143 0 0.298" euler="0 -1.570796 0">
            <joint name="right_shoulder_side" class="shoulder" axis="0 1 0" range="-1.570796 1.570796"/>
            <geom class="frame" type="sphere" pos="0 0 -0.02" size="0.05" mass="0.2"/>
            <body name="right_shoulder" pos="0.012 0 -0.04">
              <joint name="right_shoulder_up" class="shoulder" axis="1 0 0" range="-1.570796 1.570796"/>
              <geom class="frame" fromto="0 0 0 0.066 0 -0.06" size="0.045" mass="0.3"/>
              <!-- upper-arm roll; the original right side rotates this frame by pi/2 about z -->
              <body name="right_bicep" pos="0.066 0 -0.06" euler="0 0 1.570796">
                <joint name="right_bicep_rotate" class="shoulder" axis="0 0 1" range="-1.570796 1.570796"/>
                <geom class="cover" fromto="0 0 -0.02 0 -0.0278 -0.2" size="0.05" mass="0.8"/>
                <!-- elbow ('bicep' in InMoov naming): -pi/2 .. 0 (ROBOTS.md) -->
                <body name="right_forearm" pos="0 -0.0278 -0.2235">
                  <joint name="right_bicep" class="elbow" axis="-1 0 0" range="-1.570796 0"/>
                  <geom class="cover" fromto="0 0 0 -0.0091 -0.0131 -0.263" size="0.042" mass="0.6"/>
                  <body name="right_hand" pos="-0.01 -0.0144 -0.2885" euler="0 0 3.141593">
                    <joint name="right_hand" class="wrist" axis="0 0 1" range="-3.14 0"/>
                    <geom class="frame" type="box" pos="-0.0035 0 -0.0645" size="0.0465 0.022 0.0645" mass="0.3"/>
                    <!-- right thumb -->
                    <!-- right_thumb1: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                    <body name="right_thumb1" pos="-0.029 0 -0.0577" euler="3.141593 0.1 0">
                      <joint name="right_thumb1" class="finger" axis="0 0 -1" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 -0.02725 -0.0006 0.014" size="0.01" mass="0.02"/>
                      <body name="right_thumb2" pos="-0.02725 -0.0006 0.014" euler="0 2.3 -0.3">
                        <joint name="right_thumb" class="finger" axis="-1 0 0" range="0 1.57"/>
                        <geom class="finger" fromto="0 0 0 0 0 -0.035" size="0.01" mass="0.015"/>
                        <body name="right_thumb3" pos="0 0 -0.035">
                          <joint name="right_thumb3" class="finger" axis="1 0 0" range="0 1.57"/>
                          <geom class="finger" fromto="0 0 0 0 0 -0.0205" size="0.0095" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                    <!-- right index -->
                    <body name="right_index1" pos="-0.0342 -0.0015 -0.119" euler="0 -0.1 3.141593">
                      <joint name="right_index1" class="finger" axis="1 0 0" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 0 0.001 -0.03595" size="0.009" mass="0.02"/>
                      <body name="right_index2" pos="0 0.001 -0.03595">
                        <joint name="right_index" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0 -0.024" size="0.0085" mass="0.015"/>
                        <body name="right_index3" pos="0 0 -0.024">
                          <joint name="right_index3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom name="right_index_tip_geom" class="finger" fromto="0 0 0 0 0 -0.022" size="0.008" mass="0.01"/>
                          <!-- fingertip: 0.030 m beyond index3 along its local -z (ROBOTS.md) -->
                          <site name="index_tip" pos="0 0 -0.03" size="0.006" rgba="1 0.8 0 1"/>
                        </body>
                      </body>
                    </body>
                    <!-- right middle -->
                    <!-- right_middle1: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                    <body name="right_middle1" pos="-0.007 -0.00175 -0.12325" euler="0 0 3.141593">
                      <joint name="right_middle1" class="finger" axis="1 0 0" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 0 0 -0.0389" size="0.009" mass="0.02"/>
                      <body name="right_middle2" pos="0 0 -0.0389">
                        <joint name="right_middle" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.0259" size="0.0085" mass="0.015"/>
                        <body name="right_middle3" pos="0 0.0005 -0.0259">
                          <joint name="right_middle3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0 -0.022" size="0.008" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                    <!-- right ring (ring1: palm spread) -->
                    <body name="right_ring1" pos="0.00705 0 -0.0794" euler="0 -0.7 3.141593">
                      <joint name="right_ring1" class="finger" axis="0 0 1" range="0 1.57"/>
                      <geom class="finger" fromto="0 0 0 -0.0351 0.00126 -0.0166" size="0.0085" mass="0.015"/>
                      <body name="right_ring2" pos="-0.0351 0.00126 -0.0166" euler="0 0.7775 0">
                        <joint name="right_ring" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.0345" size="0.0085" mass="0.015"/>
                        <!-- right_ring3: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                        <body name="right_ring3" pos="0 0.0005 -0.0345">
                          <joint name="right_ring3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0.0004 -0.0229" size="0.008" mass="0.012"/>
                          <!-- right_ring4: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                          <body name="right_ring4" pos="0 0.0004 -0.0229">
                            <joint name="right_ring4" class="finger" axis="1 0 0" range="-1.57 0"/>
                            <geom class="finger" fromto="0 0 0 0 0 -0.0175" size="0.0075" mass="0.01"/>
                          </body>
                        </body>
                      </body>
                    </body>
                    <!-- right pinky (pinky1: palm spread) -->
                    <body name="right_pinky1" pos="0.027 0 -0.0555" euler="0 -0.7 3.141593">
                      <joint name="right_pinky1" class="finger" axis="0 0 1" range="0 1.57"/>
                      <geom class="finger" fromto="0 0 0 -0.046 0 -0.0228" size="0.008" mass="0.015"/>
                      <body name="right_pinky2" pos="-0.046 0 -0.0228" euler="0 0.93 0">
                        <joint name="right_pinky" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.031" size="0.0075" mass="0.012"/>
                        <!-- right_pinky3: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                        <body name="right_pinky3" pos="0 0.0005 -0.031">
                          <joint name="right_pinky3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0.0004 -0.0208" size="0.007" mass="0.01"/>
                          <!-- right_pinky4: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                          <body name="right_pinky4" pos="0 0.0004 -0.0208">
                            <joint name="right_pinky4" class="finger" axis="1 0 0" range="-1.57 0"/>
                            <geom class="finger" fromto="0 0 0 0 0 -0.0135" size="0.0065" mass="0.01"/>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
          <!-- left arm: exact mirror of the right arm in x (positions, frames); joint axes as listed in ROBOTS.md -->
          <!-- shoulder_side: ROBOTS.md origin/rpy; at q = 0 the local -z axis points along world -x (T-pose) -->
          <body name="left_shoulder_base" pos="-0.143 0 0.298" euler="0 1.570796 0">
            <joint name="left_shoulder_side" class="shoulder" axis="0 1 0" range="-3.141593 3.141593"/>
            <geom class="frame" type="sphere" pos="0 0 -0.02" size="0.05" mass="0.2"/>
            <body name="left_shoulder" pos="-0.012 0 -0.04">
              <joint name="left_shoulder_up" class="shoulder" axis="-1 0 0" range="-3.141593 3.141593"/>
              <geom class="frame" fromto="0 0 0 -0.066 0 -0.06" size="0.045" mass="0.3"/>
              <!-- upper-arm roll; the original right side rotates this frame by pi/2 about z; left side = exact x-mirror of it (-pi/2) -->
              <body name="left_bicep" pos="-0.066 0 -0.06" euler="0 0 -1.570796">
                <joint name="left_bicep_rotate" class="shoulder" axis="0 0 -1" range="-3.141593 3.141593"/>
                <geom class="cover" fromto="0 0 -0.02 0 -0.0278 -0.2" size="0.05" mass="0.8"/>
                <!-- elbow ('bicep' in InMoov naming): -pi/2 .. 0; the original file had lower > upper (0 .. -pi), fixed here -->
                <body name="left_forearm" pos="0 -0.0278 -0.2235">
                  <joint name="left_bicep" class="elbow" axis="-1 0 0" range="-1.570796 0"/>
                  <geom class="cover" fromto="0 0 0 0.0091 -0.0131 -0.263" size="0.042" mass="0.6"/>
                  <body name="left_hand" pos="0.01 -0.0144 -0.2885" euler="0 0 -3.141593">
                    <joint name="left_hand" class="wrist" axis="0 0 1" range="-3.141593 3.141593"/>
                    <geom class="frame" type="box" pos="0.0035 0 -0.0645" size="0.0465 0.022 0.0645" mass="0.3"/>
                    <!-- left thumb -->
                    <!-- left_thumb1: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                    <body name="left_thumb1" pos="0.029 0 -0.0577" euler="3.141593 -0.1 0">
                      <joint name="left_thumb1" class="finger" axis="0 0 1" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 0.02725 -0.0006 0.014" size="0.01" mass="0.02"/>
                      <body name="left_thumb2" pos="0.02725 -0.0006 0.014" euler="0 -2.3 0.3">
                        <joint name="left_thumb" class="finger" axis="-1 0 0" range="0 1.57"/>
                        <geom class="finger" fromto="0 0 0 0 0 -0.035" size="0.01" mass="0.015"/>
                        <body name="left_thumb3" pos="0 0 -0.035">
                          <joint name="left_thumb3" class="finger" axis="1 0 0" range="0 1.57"/>
                          <geom class="finger" fromto="0 0 0 0 0 -0.0205" size="0.0095" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                    <!-- left index -->
                    <body name="left_index1" pos="0.0342 -0.0015 -0.119" euler="0 0.1 -3.141593">
                      <joint name="left_index1" class="finger" axis="1 0 0" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 0 0.001 -0.03595" size="0.009" mass="0.02"/>
                      <body name="left_index2" pos="0 0.001 -0.03595">
                        <joint name="left_index" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0 -0.024" size="0.0085" mass="0.015"/>
                        <body name="left_index3" pos="0 0 -0.024">
                          <joint name="left_index3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0 -0.022" size="0.008" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                    <!-- left middle -->
                    <!-- left_middle1: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                    <body name="left_middle1" pos="0.007 -0.00175 -0.12325" euler="0 0 -3.141593">
                      <joint name="left_middle1" class="finger" axis="1 0 0" range="-1.57 0"/>
                      <geom class="finger" fromto="0 0 0 0 0 -0.0389" size="0.009" mass="0.02"/>
                      <body name="left_middle2" pos="0 0 -0.0389">
                        <joint name="left_middle" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.0259" size="0.0085" mass="0.015"/>
                        <body name="left_middle3" pos="0 0.0005 -0.0259">
                          <joint name="left_middle3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0 -0.022" size="0.008" mass="0.01"/>
                        </body>
                      </body>
                    </body>
                    <!-- left ring (ring1: palm spread) -->
                    <body name="left_ring1" pos="-0.00705 0 -0.0794" euler="0 0.7 -3.141593">
                      <joint name="left_ring1" class="finger" axis="0 0 -1" range="0 1.57"/>
                      <geom class="finger" fromto="0 0 0 0.0351 0.00126 -0.0166" size="0.0085" mass="0.015"/>
                      <body name="left_ring2" pos="0.0351 0.00126 -0.0166" euler="0 -0.7775 0">
                        <joint name="left_ring" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.0345" size="0.0085" mass="0.015"/>
                        <!-- left_ring3: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                        <body name="left_ring3" pos="0 0.0005 -0.0345">
                          <joint name="left_ring3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0.0004 -0.0229" size="0.008" mass="0.012"/>
                          <!-- left_ring4: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                          <body name="left_ring4" pos="0 0.0004 -0.0229">
                            <joint name="left_ring4" class="finger" axis="1 0 0" range="-1.57 0"/>
                            <geom class="finger" fromto="0 0 0 0 0 -0.0175" size="0.0075" mass="0.01"/>
                          </body>
                        </body>
                      </body>
                    </body>
                    <!-- left pinky (pinky1: palm spread) -->
                    <body name="left_pinky1" pos="-0.027 0 -0.0555" euler="0 0.7 -3.141593">
                      <joint name="left_pinky1" class="finger" axis="0 0 -1" range="0 1.57"/>
                      <geom class="finger" fromto="0 0 0 0.046 0 -0.0228" size="0.008" mass="0.015"/>
                      <body name="left_pinky2" pos="0.046 0 -0.0228" euler="0 -0.93 0">
                        <joint name="left_pinky" class="finger" axis="1 0 0" range="-1.57 0"/>
                        <geom class="finger" fromto="0 0 0 0 0.0005 -0.031" size="0.0075" mass="0.012"/>
                        <!-- left_pinky3: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                        <body name="left_pinky3" pos="0 0.0005 -0.031">
                          <joint name="left_pinky3" class="finger" axis="1 0 0" range="-1.57 0"/>
                          <geom class="finger" fromto="0 0 0 0 0.0004 -0.0208" size="0.007" mass="0.01"/>
                          <!-- left_pinky4: range -1.57..0 (original file: 0..1.57, contradicting its mimic coupling) -->
                          <body name="left_pinky4" pos="0 0.0004 -0.0208">
                            <joint name="left_pinky4" class="finger" axis="1 0 0" range="-1.57 0"/>
                            <geom class="finger" fromto="0 0 0 0 0 -0.0135" size="0.0065" mass="0.01"/>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- 53 position servos, one per joint, same names; ctrlrange = joint range -->
    <position name="waist_rotate" joint="waist_rotate" class="waist" inheritrange="1"/>
    <position name="waist_lean" joint="waist_lean" class="waist" inheritrange="1"/>
    <position name="head_tilt" joint="head_tilt" class="head" inheritrange="1"/>
    <position name="head_updown" joint="head_updown" class="head" inheritrange="1"/>
    <position name="head_leftright" joint="head_leftright" class="head" inheritrange="1"/>
    <position name="jaw" joint="jaw" class="face" inheritrange="1"/>
    <position name="eyes_updown" joint="eyes_updown" class="face" inheritrange="1"/>
    <position name="eye_leftright" joint="eye_leftright" class="face" inheritrange="1"/>
    <position name="left_eye_leftright" joint="left_eye_leftright" class="face" inheritrange="1"/>
    <position name="right_shoulder_side" joint="right_shoulder_side" class="shoulder" inheritrange="1"/>
    <position name="right_shoulder_up" joint="right_shoulder_up" class="shoulder" inheritrange="1"/>
    <position name="right_bicep_rotate" joint="right_bicep_rotate" class="shoulder" inheritrange="1"/>
    <position name="right_bicep" joint="right_bicep" class="elbow" inheritrange="1"/>
    <position name="right_hand" joint="right_hand" class="wrist" inheritrange="1"/>
    <position name="right_thumb1" joint="right_thumb1" class="finger" inheritrange="1"/>
    <position name="right_thumb" joint="right_thumb" class="finger" inheritrange="1"/>
    <position name="right_thumb3" joint="right_thumb3" class="finger" inheritrange="1"/>
    <position name="right_index1" joint="right_index1" class="finger" inheritrange="1"/>
    <position name="right_index" joint="right_index" class="finger" inheritrange="1"/>
    <position name="right_index3" joint="right_index3" class="finger" inheritrange="1"/>
    <position name="right_middle1" joint="right_middle1" class="finger" inheritrange="1"/>
    <position name="right_middle" joint="right_middle" class="finger" inheritrange="1"/>
    <position name="right_middle3" joint="right_middle3" class="finger" inheritrange="1"/>
    <position name="right_ring1" joint="right_ring1" class="finger" inheritrange="1"/>
    <position name="right_ring" joint="right_ring" class="finger" inheritrange="1"/>
    <position name="right_ring3" joint="right_ring3" class="finger" inheritrange="1"/>
    <position name="right_ring4" joint="right_ring4" class="finger" inheritrange="1"/>
    <position name="right_pinky1" joint="right_pinky1" class="finger" inheritrange="1"/>
    <position name="right_pinky" joint="right_pinky" class="finger" inheritrange="1"/>
    <position name="right_pinky3" joint="right_pinky3" class="finger" inheritrange="1"/>
    <position name="right_pinky4" joint="right_pinky4" class="finger" inheritrange="1"/>
    <position name="left_shoulder_side" joint="left_shoulder_side" class="shoulder" inheritrange="1"/>
    <position name="left_shoulder_up" joint="left_shoulder_up" class="shoulder" inheritrange="1"/>
    <position name="left_bicep_rotate" joint="left_bicep_rotate" class="shoulder" inheritrange="1"/>
    <position name="left_bicep" joint="left_bicep" class="elbow" inheritrange="1"/>
    <position name="left_hand" joint="left_hand" class="wrist" inheritrange="1"/>
    <position name="left_thumb1" joint="left_thumb1" class="finger" inheritrange="1"/>
    <position name="left_thumb" joint="left_thumb" class="finger" inheritrange="1"/>
    <position name="left_thumb3" joint="left_thumb3" class="finger" inheritrange="1"/>
    <position name="left_index1" joint="left_index1" class="finger" inheritrange="1"/>
    <position name="left_index" joint="left_index" class="finger" inheritrange="1"/>
    <position name="left_index3" joint="left_index3" class="finger" inheritrange="1"/>
    <position name="left_middle1" joint="left_middle1" class="finger" inheritrange="1"/>
    <position name="left_middle" joint="left_middle" class="finger" inheritrange="1"/>
    <position name="left_middle3" joint="left_middle3" class="finger" inheritrange="1"/>
    <position name="left_ring1" joint="left_ring1" class="finger" inheritrange="1"/>
    <position name="left_ring" joint="left_ring" class="finger" inheritrange="1"/>
    <position name="left_ring3" joint="left_ring3" class="finger" inheritrange="1"/>
    <position name="left_ring4" joint="left_ring4" class="finger" inheritrange="1"/>
    <position name="left_pinky1" joint="left_pinky1" class="finger" inheritrange="1"/>
    <position name="left_pinky" joint="left_pinky" class="finger" inheritrange="1"/>
    <position name="left_pinky3" joint="left_pinky3" class="finger" inheritrange="1"/>
    <position name="left_pinky4" joint="left_pinky4" class="finger" inheritrange="1"/>
  </actuator>
</mujoco>
