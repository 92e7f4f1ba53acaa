<!--
  retarget humanoid: an adult of 1.75 m standing height and 72 kg, authored for this project (MIT).

  Frames: Z up, metres. Rest pose (qpos0, every hinge at 0): standing upright in a T-pose (arms
  horizontal and sideways, palms down, elbows bending forward), facing +X, left side +Y, soles on
  z = 0, pelvis origin at z = 0.97 m, top of the head at z = 1.75 m.

  Proportions: segment lengths after Winter, "Biomechanics and Motor Control of Human Movement"
  (4th ed., 2009), fig. 4.1, scaled to H = 1.75 m (hip 0.52 H, knee 0.28 H, ankle 0.046 H,
  shoulder 0.81 H), arm span about H. Segment masses: Winter table 4.1 (Dempster) fractions of
  72 kg: thigh 10.0 %, shank 4.65 %, foot 1.45 %, upper arm 2.8 %, forearm 1.6 %, hand 0.6 %,
  head and neck 8.1 %, trunk 49.7 % (pelvis 14.2, abdomen 13.9, thorax 21.6).

  Joint ranges: normal active range of motion of adults, AAOS (American Academy of Orthopaedic
  Surgeons, "Joint Motion: Method of Measuring and Recording", 1965) and Kapandji, "The Physiology
  of the Joints" (vols. 1-3). Each range contains 0, the rest pose. Sign conventions (every axis
  below is chosen so that the POSITIVE angle is the motion named first):
    hip    flexion + (extension -), abduction + (adduction -), internal rotation + (external -)
           flexion -20..120, abduction -30..45, rotation -40..40
    knee   flexion + (0 = straight), 0..150
    ankle  dorsiflexion + (plantarflexion -) -50..45, inversion + (eversion -) -20..35
           (dorsiflexion: AAOS gives 20 deg, measured non-weight-bearing with the knee straight;
           loaded with the knee bent, as in a landing or a deep squat, it reaches 35-50 deg: weight-
           bearing lunge test, Bennell et al. 1998, Aust J Physiother 44(3):175-180; the CMU
           jump sample needs 39 deg)
    lumbar + chest (trunk total flexion 60 / extension 25, lateral bending 25, rotation 30, split
           lumbar 40/15, 15, 10 and thoracic 20/10, 10, 20): flexion +, lateral bending toward
           the LEFT +, axial rotation toward the LEFT (counter-clockwise seen from above) +
    neck   flexion + 50 / extension 60, lateral bending toward the left + 45, rotation left + 80
    shoulder (measured from the T-pose, i.e. from 90 deg of anatomical abduction; order of the
           triplet: abduction, flexion, rotation, so that the flexion hinge swings a hanging arm
           forward and back):
           abduction + (arm up) -120..90 (anatomical adduction 30 .. abduction 180),
           flexion + (arm forward) -60..180 (anatomical extension 60 / flexion 180),
           internal rotation + -90..90
    elbow  flexion + (forearm forward), 0..150
    wrist  flexion + (toward the palm) -70..80, radial deviation + (toward the thumb) -30..20

  Contacts: every body geom touches the floor, body geoms do not collide with each other
  (contype 2 / conaffinity 1 against the floor's 1 / 2); change the bits to enable self-contact.
  Actuators: one position servo per hinge, ctrlrange = joint range (inheritrange), kp and
  forcerange scaled to the joint (forcerange in N m: hip 300, knee 300, ankle 250, spine 200,
  shoulder 100, elbow 80, neck 50, wrist 20). Knee and ankle are sized for jumping and landing:
  peak knee extension moments reach about 4 N m/kg and ankle plantarflexion about 3 N m/kg in a
  countermovement jump (e.g. Vanezis & Lees 2005, Ergonomics 48:1594-1603), 220-290 N m at 72 kg.
-->
<mujoco model="retarget_humanoid">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <visual>
    <global offwidth="1280" offheight="720" elevation="-15" azimuth="150"/>
  </visual>

  <statistic center="0 0 0.9" extent="2"/>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1=".1 .2 .3" rgb2=".2 .3 .4"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance=".2"/>
    <material name="skin" rgba="0.8 0.62 0.5 1"/>
    <material name="sole" rgba="0.3 0.3 0.35 1"/>
  </asset>

  <default>
    <geom type="capsule" material="skin" contype="2" conaffinity="1" condim="3" friction="1 0.05 0.01"/>
    <site size="0.01" rgba="1 0.2 0.2 1" group="4"/>
    <joint type="hinge" limited="true" armature="0.01" damping="1"/>
    <position ctrllimited="true" forcelimited="true" inheritrange="1"/>

    <default class="spine">
      <joint damping="5" armature="0.05"/>
      <position kp="400" forcerange="-200 200"/>
    </default>
    <default class="neck">
      <joint damping="1" armature="0.01"/>
      <position kp="60" forcerange="-50 50"/>
    </default>
    <default class="hip">
      <joint damping="5" armature="0.05"/>
      <position kp="600" forcerange="-300 300"/>
    </default>
    <default class="knee">
      <joint damping="5" armature="0.05"/>
      <position kp="600" forcerange="-300 300"/>
    </default>
    <default class="ankle">
      <joint damping="2" armature="0.02"/>
      <!-- Ankles are stiffer than the brief's "300-600" leg servos: the upright body is an inverted
           pendulum (m g h = 72 * 9.81 * 0.95 = 670 N m/rad) standing on the ankle, knee and hip
           servos in series; with ankles at 800 it tips backwards within 5 s, at 1500 it stands
           (measured over 10 s with hips and knees at 600). -->
      <position kp="1500" forcerange="-250 250"/>
    </default>
    <default class="shoulder">
      <joint damping="2" armature="0.02"/>
      <position kp="200" forcerange="-100 100"/>
    </default>
    <default class="elbow">
      <joint damping="1" armature="0.01"/>
      <position kp="100" forcerange="-80 80"/>
    </default>
    <default class="wrist">
      <joint damping="0.5" armature="0.005"/>
      <position kp="40" forcerange="-20 20"/>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2"/>

    <body name="pelvis" pos="0 0 0.97">
      <freejoint name="root"/>
      <geom name="pelvis" fromto="-0.01 -0.065 0 -0.01 0.065 0" size="0.09" mass="10.2"/>

      <body name="lumbar" pos="0 0 0.07">
        <joint name="lumbar_flexion" axis="0 1 0" range="-15 40" class="spine"/>
        <joint name="lumbar_lateral" axis="-1 0 0" range="-15 15" class="spine"/>
        <joint name="lumbar_rotation" axis="0 0 1" range="-10 10" class="spine"/>
        <geom name="abdomen" fromto="0 -0.045 0.09 0 0.045 0.09" size="0.08" mass="10.0"/>

        <body name="chest" pos="0 0 0.17">
          <joint name="chest_flexion" axis="0 1 0" range="-10 20" class="spine"/>
          <joint name="chest_lateral" axis="-1 0 0" range="-10 10" class="spine"/>
          <joint name="chest_rotation" axis="0 0 1" range="-20 20" class="spine"/>
          <geom name="chest" fromto="0 -0.08 0.14 0 0.08 0.14" size="0.11" mass="15.0"/>

          <body name="neck" pos="0 0 0.28">
            <joint name="neck_flexion" axis="0 1 0" range="-60 50" class="neck"/>
            <joint name="neck_lateral" axis="-1 0 0" range="-45 45" class="neck"/>
            <joint name="neck_rotation" axis="0 0 1" range="-80 80" class="neck"/>
            <geom name="neck" fromto="0 0 0 0 0 0.09" size="0.05" mass="1.0"/>

            <body name="head" pos="0 0 0.11">
              <geom name="head" type="sphere" pos="0.015 0 0.055" size="0.095" mass="4.8"/>
              <site name="head_site" pos="0.015 0 0.055"/>
              <site name="head_top" pos="0 0 0.15"/>
            </body>
          </body>

          <body name="left_clavicle" pos="0 0.03 0.21">
            <geom name="left_clavicle" fromto="0 0.01 0 0 0.13 0" size="0.035" mass="0.3"/>
            <body name="left_upper_arm" pos="0 0.15 0">
              <joint name="left_shoulder_abduction" axis="1 0 0" range="-120 90" class="shoulder"/>
              <joint name="left_shoulder_flexion" axis="0 0 -1" range="-60 180" class="shoulder"/>
              <joint name="left_shoulder_rotation" axis="0 1 0" range="-90 90" class="shoulder"/>
              <geom name="left_upper_arm" fromto="0 0.03 0 0 0.26 0" size="0.045" mass="2.0"/>
              <body name="left_forearm" pos="0 0.29 0">
                <joint name="left_elbow" axis="0 0 -1" range="0 150" class="elbow"/>
                <geom name="left_forearm" fromto="0 0.02 0 0 0.22 0" size="0.037" mass="1.15"/>
                <body name="left_hand" pos="0 0.24 0">
                  <joint name="left_wrist_flexion" axis="-1 0 0" range="-70 80" class="wrist"/>
                  <joint name="left_wrist_deviation" axis="0 0 -1" range="-30 20" class="wrist"/>
                  <geom name="left_hand" type="box" pos="0 0.085 0" size="0.045 0.08 0.015" mass="0.43"/>
                  <site name="left_hand_site" pos="0 0.07 -0.015"/>
                </body>
              </body>
            </body>
          </body>

          <body name="right_clavicle" pos="0 -0.03 0.21">
            <geom name="right_clavicle" fromto="0 -0.01 0 0 -0.13 0" size="0.035" mass="0.3"/>
            <body name="right_upper_arm" pos="0 -0.15 0">
              <joint name="right_shoulder_abduction" axis="-1 0 0" range="-120 90" class="shoulder"/>
              <joint name="right_shoulder_flexion" axis="0 0 1" range="-60 180" class="shoulder"/>
              <joint name="right_shoulder_rotation" axis="0 1 0" range="-90 90" class="shoulder"/>
              <geom name="right_upper_arm" fromto="0 -0.03 0 0 -0.26 0" size="0.045" mass="2.0"/>
              <body name="right_forearm" pos="0 -0.29 0">
                <joint name="right_elbow" axis="0 0 1" range="0 150" class="elbow"/>
                <geom name="right_forearm" fromto="0 -0.02 0 0 -0.22 0" size="0.037" mass="1.15"/>
                <body name="right_hand" pos="0 -0.24 0">
                  <joint name="right_wrist_flexion" axis="1 0 0" range="-70 80" class="wrist"/>
                  <joint name="right_wrist_deviation" axis="0 0 1" range="-30 20" class="wrist"/>
                  <geom name="right_hand" type="box" pos="0 -0.085 0" size="0.045 0.08 0.015" mass="0.43"/>
                  <site name="right_hand_site" pos="0 -0.07 -0.015"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <body name="left_thigh" pos="0 0.09 -0.06">
        <joint name="left_hip_flexion" axis="0 -1 0" range="-20 120" class="hip"/>
        <joint name="left_hip_abduction" axis="1 0 0" range="-30 45" class="hip"/>
        <joint name="left_hip_rotation" axis="0 0 -1" range="-40 40" class="hip"/>
        <geom name="left_thigh" fromto="0 0 -0.03 0 0 -0.38" size="0.065" mass="7.2"/>
        <body name="left_shin" pos="0 0 -0.42">
          <joint name="left_knee" axis="0 1 0" range="0 150" class="knee"/>
          <geom name="left_shin" fromto="0 0 -0.02 0 0 -0.36" size="0.05" mass="3.35"/>
          <body name="left_foot" pos="0 0 -0.41">
            <joint name="left_ankle_flexion" axis="0 -1 0" range="-50 45" class="ankle"/>
            <joint name="left_ankle_inversion" axis="-1 0 0" range="-20 35" class="ankle"/>
            <geom name="left_foot" type="box" pos="0.075 0 -0.055" size="0.13 0.045 0.025" mass="1.05" material="sole"/>
            <site name="left_heel" pos="-0.045 0 -0.08"/>
            <site name="left_toe" pos="0.195 0 -0.08"/>
          </body>
        </body>
      </body>

      <body name="right_thigh" pos="0 -0.09 -0.06">
        <joint name="right_hip_flexion" axis="0 -1 0" range="-20 120" class="hip"/>
        <joint name="right_hip_abduction" axis="-1 0 0" range="-30 45" class="hip"/>
        <joint name="right_hip_rotation" axis="0 0 1" range="-40 40" class="hip"/>
        <geom name="right_thigh" fromto="0 0 -0.03 0 0 -0.38" size="0.065" mass="7.2"/>
        <body name="right_shin" pos="0 0 -0.42">
          <joint name="right_knee" axis="0 1 0" range="0 150" class="knee"/>
          <geom name="right_shin" fromto="0 0 -0.02 0 0 -0.36" size="0.05" mass="3.35"/>
          <body name="right_foot" pos="0 0 -0.41">
            <joint name="right_ankle_flexion" axis="0 -1 0" range="-50 45" class="ankle"/>
            <joint name="right_ankle_inversion" axis="1 0 0" range="-20 35" class="ankle"/>
            <geom name="right_foot" type="box" pos="0.075 0 -0.055" size="0.13 0.045 0.025" mass="1.05" material="sole"/>
            <site name="right_heel" pos="-0.045 0 -0.08"/>
            <site name="right_toe" pos="0.195 0 -0.08"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="lumbar_flexion" joint="lumbar_flexion" class="spine"/>
    <position name="lumbar_lateral" joint="lumbar_lateral" class="spine"/>
    <position name="lumbar_rotation" joint="lumbar_rotation" class="spine"/>
    <position name="chest_flexion" joint="chest_flexion" class="spine"/>
    <position name="chest_lateral" joint="chest_lateral" class="spine"/>
    <position name="chest_rotation" joint="chest_rotation" class="spine"/>
    <position name="neck_flexion" joint="neck_flexion" class="neck"/>
    <position name="neck_lateral" joint="neck_lateral" class="neck"/>
    <position name="neck_rotation" joint="neck_rotation" class="neck"/>
    <position name="left_shoulder_abduction" joint="left_shoulder_abduction" class="shoulder"/>
    <position name="left_shoulder_flexion" joint="left_shoulder_flexion" class="shoulder"/>
    <position name="left_shoulder_rotation" joint="left_shoulder_rotation" class="shoulder"/>
    <position name="left_elbow" joint="left_elbow" class="elbow"/>
    <position name="left_wrist_flexion" joint="left_wrist_flexion" class="wrist"/>
    <position name="left_wrist_deviation" joint="left_wrist_deviation" class="wrist"/>
    <position name="right_shoulder_abduction" joint="right_shoulder_abduction" class="shoulder"/>
    <position name="right_shoulder_flexion" joint="right_shoulder_flexion" class="shoulder"/>
    <position name="right_shoulder_rotation" joint="right_shoulder_rotation" class="shoulder"/>
    <position name="right_elbow" joint="right_elbow" class="elbow"/>
    <position name="right_wrist_flexion" joint="right_wrist_flexion" class="wrist"/>
    <position name="right_wrist_deviation" joint="right_wrist_deviation" class="wrist"/>
    <position name="left_hip_flexion" joint="left_hip_flexion" class="hip"/>
    <position name="left_hip_abduction" joint="left_hip_abduction" class="hip"/>
    <position name="left_hip_rotation" joint="left_hip_rotation" class="hip"/>
    <position name="left_knee" joint="left_knee" class="knee"/>
    <position name="left_ankle_flexion" joint="left_ankle_flexion" class="ankle"/>
    <position name="left_ankle_inversion" joint="left_ankle_inversion" class="ankle"/>
    <position name="right_hip_flexion" joint="right_hip_flexion" class="hip"/>
    <position name="right_hip_abduction" joint="right_hip_abduction" class="hip"/>
    <position name="right_hip_rotation" joint="right_hip_rotation" class="hip"/>
    <position name="right_knee" joint="right_knee" class="knee"/>
    <position name="right_ankle_flexion" joint="right_ankle_flexion" class="ankle"/>
    <position name="right_ankle_inversion" joint="right_ankle_inversion" class="ankle"/>
  </actuator>
</mujoco>
