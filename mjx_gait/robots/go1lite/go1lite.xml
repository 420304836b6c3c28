<!--
  go1lite: a 12-13 kg quadruped of the Unitree Go1's size and leg design, written for mjx_gait
  from published dimensions and masses (docs/robots.md cites them); no third-party model file
  is used. Frame: x forward, y left, z up; SI units, angles in degrees (ctrlrange: radians).

  Per leg: hip pitch ("thigh") and knee ("calf") joints, both about +y as Unitree's: a positive
  thigh angle swings the leg BACKWARD, a negative calf angle FLEXES the knee. All four knees
  point backward. The abduction ("hip") joint is held fixed, as the ERS-7 model's J2: its
  motor housing is a mass on the trunk. robot.yaml's signs map the CPG's (Sony's) convention
  onto these joints: fore hip -1, hind hip +1, knees -1.

  Joint ranges: Go1's calf range [-2.818, -0.888] rad; the thigh's published [-0.686, 4.501]
  rad is narrowed to [-0.686, 1.571] (39.3 deg forward .. 90 deg back), the part a walking gait
  can use. The genome's bounds are derived from these ranges (genome rule joint_limits).
-->
<mujoco model="go1lite">
  <compiler angle="degree" inertiafromgeom="true" autolimits="true"/>
  <!-- 2 ms as the ERS-7's; implicitfast integrates the servos' kv implicitly -->
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal" solver="Newton"
          iterations="3" ls_iterations="6"/>
  <size memory="2M"/>

  <default>
    <!-- armature: the reflected rotor inertia of a Go1-class geared motor (~0.01 kg m^2);
         damping and frictionloss-free: the servo's kv is the only damping -->
    <joint type="hinge" armature="0.01" damping="0.1"/>
    <!-- Position servos (physics.servo: position): kp 60 N m/rad sags the stance knee ~4 deg
         under 12.7 kg; force ranges are Go1's torque limits (thigh 23.7, calf 35.55 N m) -->
    <default class="hip">
      <position kp="60" kv="2" forcerange="-23.7 23.7"/>
    </default>
    <default class="knee">
      <position kp="60" kv="2" forcerange="-35.55 35.55"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.33 1"/>
    </default>
    <default class="collision">
      <!-- contact time constant 10 ms (MuJoCo's default 20 ms lets the 12.7 kg robot sink
           6.5 mm into the floor at a foot; 10 ms = 5 steps of 2 ms, still stable) -->
      <geom contype="0" conaffinity="1" group="3" density="0" condim="3"
            friction="1 0.005 0.0001" solref="0.01 1" rgba="0.2 0.6 0.9 0.4"/>
      <default class="paw">
        <!-- rubber foot: r 0.02 m -->
        <geom type="sphere" size="0.02" friction="1 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512"
             rgb1="0.32 0.34 0.38" rgb2="0.42 0.44 0.48"/>
    <material name="grid" texture="grid" texrepeat="10 10" texuniform="true" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid"
          contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" solref="0.01 1"/>
    <!-- trunk frame at the hip-axis height; initial_qpos puts the feet on the floor -->
    <body name="trunk" pos="0 0 0.35">
      <freejoint name="root"/>
      <!-- Go1 trunk: 0.3762 x 0.0935 x 0.114 m, 5.204 kg -->
      <geom name="trunk_shell" class="visual" type="box" size="0.1881 0.04675 0.057" mass="5.204"
            rgba="0.75 0.75 0.78 1"/>
      <geom name="trunk_collision" class="collision" type="box" size="0.1881 0.04675 0.057"/>
      <site name="imu" pos="0 0 0" size="0.01" rgba="1 0 0 1"/>
      <!-- LF: hip housing (abduction motor, fixed) at (+0.1881, +0.04675); thigh +0.08 outboard -->
      <geom name="LF_hip" class="visual" type="cylinder" size="0.046 0.02" pos="0.1881 0.04675 0"
            euler="90 0 0" mass="0.68"/>
      <body name="LF_thigh" pos="0.1881 0.12675 0">
        <joint name="LF_thigh_joint" axis="0 1 0" range="-39.3 90"/>
        <geom class="visual" type="capsule" size="0.022" fromto="0 0 0 0 0 -0.213" mass="1.009"/>
        <body name="LF_calf" pos="0 0 -0.213">
          <joint name="LF_calf_joint" axis="0 1 0" range="-161.5 -50.9"/>
          <geom class="visual" type="capsule" size="0.013" fromto="0 0 0 0 0 -0.213" mass="0.196"/>
          <geom name="LF_knee" class="collision" type="sphere" size="0.025"/>
          <geom name="LF_foot" class="paw" pos="0 0 -0.213"/>
          <site name="LF_foot" pos="0 0 -0.213" size="0.024" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <!-- RF: hip housing (abduction motor, fixed) at (+0.1881, -0.04675); thigh -0.08 outboard -->
      <geom name="RF_hip" class="visual" type="cylinder" size="0.046 0.02" pos="0.1881 -0.04675 0"
            euler="90 0 0" mass="0.68"/>
      <body name="RF_thigh" pos="0.1881 -0.12675 0">
        <joint name="RF_thigh_joint" axis="0 1 0" range="-39.3 90"/>
        <geom class="visual" type="capsule" size="0.022" fromto="0 0 0 0 0 -0.213" mass="1.009"/>
        <body name="RF_calf" pos="0 0 -0.213">
          <joint name="RF_calf_joint" axis="0 1 0" range="-161.5 -50.9"/>
          <geom class="visual" type="capsule" size="0.013" fromto="0 0 0 0 0 -0.213" mass="0.196"/>
          <geom name="RF_knee" class="collision" type="sphere" size="0.025"/>
          <geom name="RF_foot" class="paw" pos="0 0 -0.213"/>
          <site name="RF_foot" pos="0 0 -0.213" size="0.024" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <!-- LH: hip housing (abduction motor, fixed) at (-0.1881, +0.04675); thigh +0.08 outboard -->
      <geom name="LH_hip" class="visual" type="cylinder" size="0.046 0.02" pos="-0.1881 0.04675 0"
            euler="90 0 0" mass="0.68"/>
      <body name="LH_thigh" pos="-0.1881 0.12675 0">
        <joint name="LH_thigh_joint" axis="0 1 0" range="-39.3 90"/>
        <geom class="visual" type="capsule" size="0.022" fromto="0 0 0 0 0 -0.213" mass="1.009"/>
        <body name="LH_calf" pos="0 0 -0.213">
          <joint name="LH_calf_joint" axis="0 1 0" range="-161.5 -50.9"/>
          <geom class="visual" type="capsule" size="0.013" fromto="0 0 0 0 0 -0.213" mass="0.196"/>
          <geom name="LH_knee" class="collision" type="sphere" size="0.025"/>
          <geom name="LH_foot" class="paw" pos="0 0 -0.213"/>
          <site name="LH_foot" pos="0 0 -0.213" size="0.024" rgba="1 1 0 0.3"/>
        </body>
      </body>
      <!-- RH: hip housing (abduction motor, fixed) at (-0.1881, -0.04675); thigh -0.08 outboard -->
      <geom name="RH_hip" class="visual" type="cylinder" size="0.046 0.02" pos="-0.1881 -0.04675 0"
            euler="90 0 0" mass="0.68"/>
      <body name="RH_thigh" pos="-0.1881 -0.12675 0">
        <joint name="RH_thigh_joint" axis="0 1 0" range="-39.3 90"/>
        <geom class="visual" type="capsule" size="0.022" fromto="0 0 0 0 0 -0.213" mass="1.009"/>
        <body name="RH_calf" pos="0 0 -0.213">
          <joint name="RH_calf_joint" axis="0 1 0" range="-161.5 -50.9"/>
          <geom class="visual" type="capsule" size="0.013" fromto="0 0 0 0 0 -0.213" mass="0.196"/>
          <geom name="RH_knee" class="collision" type="sphere" size="0.025"/>
          <geom name="RH_foot" class="paw" pos="0 0 -0.213"/>
          <site name="RH_foot" pos="0 0 -0.213" size="0.024" rgba="1 1 0 0.3"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="LF_thigh" joint="LF_thigh_joint" class="hip" ctrlrange="-0.686 1.571"/>
    <position name="LF_calf" joint="LF_calf_joint" class="knee" ctrlrange="-2.818 -0.888"/>
    <position name="RF_thigh" joint="RF_thigh_joint" class="hip" ctrlrange="-0.686 1.571"/>
    <position name="RF_calf" joint="RF_calf_joint" class="knee" ctrlrange="-2.818 -0.888"/>
    <position name="LH_thigh" joint="LH_thigh_joint" class="hip" ctrlrange="-0.686 1.571"/>
    <position name="LH_calf" joint="LH_calf_joint" class="knee" ctrlrange="-2.818 -0.888"/>
    <position name="RH_thigh" joint="RH_thigh_joint" class="hip" ctrlrange="-0.686 1.571"/>
    <position name="RH_calf" joint="RH_calf_joint" class="knee" ctrlrange="-2.818 -0.888"/>
  </actuator>

  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <subtreecom name="com" body="trunk"/>
    <framepos name="torso_pos" objtype="xbody" objname="trunk"/>
    <framequat name="torso_quat" objtype="xbody" objname="trunk"/>
    <framepos name="LF_paw_pos" objtype="site" objname="LF_foot"/>
    <framepos name="RF_paw_pos" objtype="site" objname="RF_foot"/>
    <framepos name="LH_paw_pos" objtype="site" objname="LH_foot"/>
    <framepos name="RH_paw_pos" objtype="site" objname="RH_foot"/>
    <touch name="LF_touch" site="LF_foot"/>
    <touch name="RF_touch" site="RF_foot"/>
    <touch name="LH_touch" site="LH_foot"/>
    <touch name="RH_touch" site="RH_foot"/>
    <framelinvel name="imu_vel" objtype="site" objname="imu"/>
    <!-- after the sensors above: actuator force (N m) and joint velocity (rad/s), actuator
         order, the joint power of the cost of transport -->
    <actuatorfrc name="LF_thigh_frc" actuator="LF_thigh"/>
    <actuatorfrc name="LF_calf_frc" actuator="LF_calf"/>
    <actuatorfrc name="RF_thigh_frc" actuator="RF_thigh"/>
    <actuatorfrc name="RF_calf_frc" actuator="RF_calf"/>
    <actuatorfrc name="LH_thigh_frc" actuator="LH_thigh"/>
    <actuatorfrc name="LH_calf_frc" actuator="LH_calf"/>
    <actuatorfrc name="RH_thigh_frc" actuator="RH_thigh"/>
    <actuatorfrc name="RH_calf_frc" actuator="RH_calf"/>
    <jointvel name="LF_thigh_vel" joint="LF_thigh_joint"/>
    <jointvel name="LF_calf_vel" joint="LF_calf_joint"/>
    <jointvel name="RF_thigh_vel" joint="RF_thigh_joint"/>
    <jointvel name="RF_calf_vel" joint="RF_calf_joint"/>
    <jointvel name="LH_thigh_vel" joint="LH_thigh_joint"/>
    <jointvel name="LH_calf_vel" joint="LH_calf_joint"/>
    <jointvel name="RH_thigh_vel" joint="RH_thigh_joint"/>
    <jointvel name="RH_calf_vel" joint="RH_calf_joint"/>
  </sensor>
</mujoco>
