<!--
  Sony AIBO ERS-7 for mjx_gait: a crawl-gait model, built from public numbers
  (Webots AiboErs7.proto + Tekkotsu ERS7Info.h geometry; docs/design.md#the-robot-model). Frame: x forward, y left, z up; SI units.

  SIGN CONVENTION (Sony's joint signs, as in the Webots ERS-7 the paper used):
    J1 hip pitch  fore axis (0,-1,0): positive swings the fore leg FORWARD.
                  hind axis (0,+1,0): positive swings the hind leg BACKWARD.
    J3 knee       fore axis (0,-1,0), hind axis (0,+1,0): positive BENDS the knee on both pairs,
                  which lifts the paw (fore paw moves ahead of the knee, hind paw behind it).
    With these axes the paper's genome (hip offsets fore -40..20, hind -20..40; knee stance
    values) is fed straight through as joint targets, converted from degrees to radians.
  J2 (abduction) is held fixed for this gait, so it is not modelled as a joint: each thigh is
  rigidly attached to its hip housing. The head (neck, pan, head, ears: 0.225 kg) is frozen and
  lumped on the torso as a mass-carrying visual geom.

  Only mjx_gait/sim/model.py reads this file, through its spec mjx_gait/robots/ers7/robot.yaml
  (joint, actuator, geom, site and sensor names, signs, stand pose); everything else asks them.
-->
<mujoco model="ers7">
  <!-- Angles in this file are degrees, EXCEPT actuator ctrlrange, which MuJoCo never converts:
       those are radians. -->
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>

  <!-- timestep 2 ms: chosen by benchmarks/timestep_study.py (docs/timestep.md). The largest
       step whose velocity and WSM stay within 5 % and vibration within 10 % of 1 ms on 8 varied
       gaits; at 4-5 ms the fast gaits lose 7-9 % of their speed with any first-order
       integrator (RK4 at 5 ms passes but costs as much per second of gait). 2 ms divides the
       30 ms sample period (15 steps).
       implicitfast integrates the servos' velocity feedback (kv) implicitly.
       Newton with 3 iterations / 6 line-search steps: the lean settings that keep the
       objectives within the study's tolerance (1 iteration breaks the gait, docs/design.md#measured-facts). -->
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal" solver="Newton"
          iterations="3" ls_iterations="6"/>

  <size memory="1M"/>

  <default>
    <!-- Joints: armature models the reflected inertia of the geared servo (keeps the light
         shins stable); a little damping for the gearbox friction. -->
    <joint type="hinge" armature="0.002" damping="0.01"/>
    <!-- Position servos. kp 8 N m/rad: stiff enough that the stance legs do not sag under the
         1.6 kg body (kp 3 sagged on a prototype), soft enough to stay stable at 2-5 ms.
         kv 0.15 N m s/rad: damps the servo to about critical for the leg's inertia.
         forcerange +-3 N m: below Webots' 5.45 N m cap, ~10x the static holding torque. -->
    <position kp="8" kv="0.15" forcerange="-3 3"/>
    <default class="visual">
      <!-- Visual geoms carry the mass (inertia from geoms) and never collide. -->
      <geom contype="0" conaffinity="0" group="1" rgba="0.85 0.85 0.88 1"/>
    </default>
    <default class="collision">
      <!-- Collision geoms are massless and collide only with the floor (floor contype=1,
           robot conaffinity=1, robot contype=0): no robot-robot contacts at all. -->
      <geom contype="0" conaffinity="1" group="3" density="0" condim="3"
            friction="1 0.005 0.0001" rgba="0.2 0.6 0.9 0.4"/>
      <default class="paw">
        <!-- rubber paw pad: the only geoms meant to touch the floor while walking -->
        <geom type="sphere" size="0.015" friction="1 0.005 0.0001" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.32 0.34 0.38" rgb2="0.42 0.44 0.48"/>
    <!-- 0.1 m squares (texrepeat 1 per metre x 10): speed is visible in a video -->
    <material name="grid" texture="grid" texrepeat="10 10" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001"/>

    <!-- Torso: body frame at the hip-axis height (docs/design.md#the-robot-model: J1 axes at z = 0). The initial
         height here is overwritten by model.initial_qpos(), which puts the paws on the floor. -->
    <body name="torso" pos="0 0 0.16">
      <freejoint name="root"/>
      <!-- shell 0.233 x 0.100 x 0.115, 0.613 kg with its COM 0.02 below the body centre -->
      <geom name="torso_shell" class="visual" type="box" size="0.1165 0.05 0.0575"
            pos="0 0 -0.02" mass="0.613"/>
      <!-- frozen head group lumped here: 0.225 kg at (0.148, 0, 0.089) -->
      <geom name="head" class="visual" type="box" size="0.045 0.04 0.04" pos="0.148 0 0.089"
            mass="0.225"/>
      <!-- torso collision: two spheres (fore, hind) of the published shape; a capsule would
           cost two contact slots, a sphere one. Only touch the floor when the robot falls. -->
      <geom name="torso_fore" class="collision" type="sphere" size="0.064" pos="0.058 0 0.005"/>
      <geom name="torso_hind" class="collision" type="sphere" size="0.062" pos="-0.061 0 0.002"/>
      <!-- accelerometer at the COM of the torso + lumped head (0.838 kg):
           x = 0.225*0.148/0.838, z = (0.613*-0.02 + 0.225*0.089)/0.838 -->
      <site name="imu" pos="0.0397 0 0.0093" size="0.006" rgba="1 0 0 1"/>

      <!-- Legs. Hip (J1) axes at (+-0.065, +-0.0625, 0); hip -> knee 0.0695 down and 0.009
           forward (fore) / backward (hind); knees at y = +-0.0578 (0.0047 inboard).
           Knee -> paw centre at J3 = 0: fore (-0.0055, 0, -0.0658), hind (+0.0141, 0, -0.0676).
           Per leg 0.196 kg: hip housing 0.050, thigh 0.073 (COM 0.040 down the thigh),
           shin + paw 0.073 (COM 0.040 down the shin). -->
      <body name="LF_thigh" pos="0.065 0.0625 0">
        <joint name="LF_J1" axis="0 -1 0" range="-120 135"/>
        <geom class="visual" type="cylinder" size="0.032 0.005" euler="90 0 0" mass="0.05"/>
        <geom class="visual" type="box" size="0.0165 0.014 0.0325" pos="0.00514 -0.0027 -0.0397"
              euler="0 -7.4 0" mass="0.073"/>
        <body name="LF_shin" pos="0.009 -0.0047 -0.0695">
          <joint name="LF_J3" axis="0 -1 0" range="-30 127"/>
          <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 -0.0055 0 -0.0658" mass="0.073"/>
          <geom name="LF_knee" class="collision" type="sphere" size="0.014"/>
          <geom name="LF_paw" class="paw" pos="-0.0055 0 -0.0658"/>
          <site name="LF_paw" pos="-0.0055 0 -0.0658" size="0.017" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <body name="RF_thigh" pos="0.065 -0.0625 0">
        <joint name="RF_J1" axis="0 -1 0" range="-120 135"/>
        <geom class="visual" type="cylinder" size="0.032 0.005" euler="90 0 0" mass="0.05"/>
        <geom class="visual" type="box" size="0.0165 0.014 0.0325" pos="0.00514 0.0027 -0.0397"
              euler="0 -7.4 0" mass="0.073"/>
        <body name="RF_shin" pos="0.009 0.0047 -0.0695">
          <joint name="RF_J3" axis="0 -1 0" range="-30 127"/>
          <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 -0.0055 0 -0.0658" mass="0.073"/>
          <geom name="RF_knee" class="collision" type="sphere" size="0.014"/>
          <geom name="RF_paw" class="paw" pos="-0.0055 0 -0.0658"/>
          <site name="RF_paw" pos="-0.0055 0 -0.0658" size="0.017" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <body name="LH_thigh" pos="-0.065 0.0625 0">
        <joint name="LH_J1" axis="0 1 0" range="-135 120"/>
        <geom class="visual" type="cylinder" size="0.032 0.005" euler="90 0 0" mass="0.05"/>
        <geom class="visual" type="box" size="0.0165 0.014 0.0325" pos="-0.00514 -0.0027 -0.0397"
              euler="0 7.4 0" mass="0.073"/>
        <body name="LH_shin" pos="-0.009 -0.0047 -0.0695">
          <joint name="LH_J3" axis="0 1 0" range="-30 127"/>
          <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.0141 0 -0.0676" mass="0.073"/>
          <geom name="LH_knee" class="collision" type="sphere" size="0.014"/>
          <geom name="LH_paw" class="paw" pos="0.0141 0 -0.0676"/>
          <site name="LH_paw" pos="0.0141 0 -0.0676" size="0.017" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <body name="RH_thigh" pos="-0.065 -0.0625 0">
        <joint name="RH_J1" axis="0 1 0" range="-135 120"/>
        <geom class="visual" type="cylinder" size="0.032 0.005" euler="90 0 0" mass="0.05"/>
        <geom class="visual" type="box" size="0.0165 0.014 0.0325" pos="-0.00514 0.0027 -0.0397"
              euler="0 7.4 0" mass="0.073"/>
        <body name="RH_shin" pos="-0.009 0.0047 -0.0695">
          <joint name="RH_J3" axis="0 1 0" range="-30 127"/>
          <geom class="visual" type="capsule" size="0.012" fromto="0 0 0 0.0141 0 -0.0676" mass="0.073"/>
          <geom name="RH_knee" class="collision" type="sphere" size="0.014"/>
          <geom name="RH_paw" class="paw" pos="0.0141 0 -0.0676"/>
          <site name="RH_paw" pos="0.0141 0 -0.0676" size="0.017" rgba="1 1 0 0.3"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- ctrlrange = the joint limits, in RADIANS (hip fore -120..135, hind -135..120, knee
       -30..127 deg): a target outside is clamped as the real servo would be. -->
  <actuator>
    <position name="LF_J1" joint="LF_J1" ctrlrange="-2.0944 2.3562"/>
    <position name="LF_J3" joint="LF_J3" ctrlrange="-0.5236 2.2166"/>
    <position name="RF_J1" joint="RF_J1" ctrlrange="-2.0944 2.3562"/>
    <position name="RF_J3" joint="RF_J3" ctrlrange="-0.5236 2.2166"/>
    <position name="LH_J1" joint="LH_J1" ctrlrange="-2.3562 2.0944"/>
    <position name="LH_J3" joint="LH_J3" ctrlrange="-0.5236 2.2166"/>
    <position name="RH_J1" joint="RH_J1" ctrlrange="-2.3562 2.0944"/>
    <position name="RH_J3" joint="RH_J3" ctrlrange="-0.5236 2.2166"/>
  </actuator>

  <!-- Everything the objectives need, read the same way by the MJX and MuJoCo C backends.
       Order matters: model.py slices sensordata by these names. -->
  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <subtreecom name="com" body="torso"/>
    <!-- objtype "xbody" is the body frame; "body" would be its inertial (principal-axes) frame -->
    <framepos name="torso_pos" objtype="xbody" objname="torso"/>
    <framequat name="torso_quat" objtype="xbody" objname="torso"/>
    <framepos name="LF_paw_pos" objtype="site" objname="LF_paw"/>
    <framepos name="RF_paw_pos" objtype="site" objname="RF_paw"/>
    <framepos name="LH_paw_pos" objtype="site" objname="LH_paw"/>
    <framepos name="RH_paw_pos" objtype="site" objname="RH_paw"/>
    <touch name="LF_touch" site="LF_paw"/>
    <touch name="RF_touch" site="RF_paw"/>
    <touch name="LH_touch" site="LH_paw"/>
    <touch name="RH_touch" site="RH_paw"/>
    <!-- world-frame velocity of the accelerometer point: Webots' accelerometer is the change
         of this over each sample period (objectives.webots_accelerometer) -->
    <framelinvel name="imu_vel" objtype="site" objname="imu"/>
    <!-- after the sensors above (their values are unchanged): actuator force (N m, gear 1)
         and joint velocity (rad/s) of the 8 leg joints, in actuator order, for the mechanical
         power of the cost of transport (objectives.mechanical_power_w) -->
    <actuatorfrc name="LF_J1_frc" actuator="LF_J1"/>
    <actuatorfrc name="LF_J3_frc" actuator="LF_J3"/>
    <actuatorfrc name="RF_J1_frc" actuator="RF_J1"/>
    <actuatorfrc name="RF_J3_frc" actuator="RF_J3"/>
    <actuatorfrc name="LH_J1_frc" actuator="LH_J1"/>
    <actuatorfrc name="LH_J3_frc" actuator="LH_J3"/>
    <actuatorfrc name="RH_J1_frc" actuator="RH_J1"/>
    <actuatorfrc name="RH_J3_frc" actuator="RH_J3"/>
    <jointvel name="LF_J1_vel" joint="LF_J1"/>
    <jointvel name="LF_J3_vel" joint="LF_J3"/>
    <jointvel name="RF_J1_vel" joint="RF_J1"/>
    <jointvel name="RF_J3_vel" joint="RF_J3"/>
    <jointvel name="LH_J1_vel" joint="LH_J1"/>
    <jointvel name="LH_J3_vel" joint="LH_J3"/>
    <jointvel name="RH_J1_vel" joint="RH_J1"/>
    <jointvel name="RH_J3_vel" joint="RH_J3"/>
  </sensor>
</mujoco>
