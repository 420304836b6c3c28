# Sony AIBO ERS-7: the paper's robot (Oliveira et al.), the default `robot: ers7`.
# Its MJCF is assets/ers7.xml (shipped as mjx_gait.assets); docs/design.md#the-robot-model.
name: ers7
description: Sony AIBO ERS-7, 1.6 kg; hip pitch (J1) and knee (J3) per leg, abduction fixed
mjcf: package:ers7.xml
body_length_m: 0.233          # torso shell length (m): speeds in body lengths/s
timestep_s: 0.002             # the XML's (docs/timestep.md)
# Per leg: (hip pitch, knee). The XML's axes already are Sony's signs, so every sign is +1.
joints:
  LF: [LF_J1, LF_J3]
  RF: [RF_J1, RF_J3]
  LH: [LH_J1, LH_J3]
  RH: [RH_J1, RH_J3]
actuators:
  LF: [LF_J1, LF_J3]
  RF: [RF_J1, RF_J3]
  LH: [LH_J1, LH_J3]
  RH: [RH_J1, RH_J3]
signs:
  LF: [1, 1]
  RF: [1, 1]
  LH: [1, 1]
  RH: [1, 1]
paws: {LF: LF_paw, RF: RF_paw, LH: LH_paw, RH: RH_paw}
shins: {LF: LF_shin, RF: RF_shin, LH: LH_shin, RH: RH_shin}
imu_site: imu
trunk: torso
sensors:
  accelerometer: imu_acc
  com: com
  torso_pos: torso_pos
  torso_quat: torso_quat
  paw_pos: {LF: LF_paw_pos, RF: RF_paw_pos, LH: LH_paw_pos, RH: RH_paw_pos}
  touch: {LF: LF_touch, RF: RF_touch, LH: LH_touch, RH: RH_touch}
  imu_vel: imu_vel
  # optional: the joint power of the cost of transport (actuator order)
  joint_frc: [LF_J1_frc, LF_J3_frc, RF_J1_frc, RF_J3_frc, LH_J1_frc, LH_J3_frc, RH_J1_frc, RH_J3_frc]
  joint_vel: [LF_J1_vel, LF_J3_vel, RF_J1_vel, RF_J3_vel, LH_J1_vel, LH_J3_vel, RH_J1_vel, RH_J3_vel]
# Nominal stand: hips straight, knees bent 30 deg (~0.143 m hip height).
stand_deg: {fore: [0.0, 30.0], hind: [0.0, 30.0]}
settle: {ramp_s: 0.5, hold_s: 0.25}
# The fore and hind hip axes are 0.13 m apart (the stand's pitch levels the paws over it).
hip_span_m: 0.13
# The torso origin (hip-axis height, ~0.146 m standing) below 0.07 m: its collision spheres
# (r 0.062-0.064) are about to touch the floor. Tilt from upright beyond 45 deg.
fall: {height_m: 0.07, tilt_deg: 45.0}
# The paper's eqs. 3-4 (mjx_gait.sim.genome's docstring derives the K boxes).
genome:
  rule: eq4
  lower: [0.01, 0.01, 0.0, -45.0, -40.0, -20.0, 1.0]
  upper: [60.0, 60.0, 90.0, 60.0, 20.0, 40.0, 12.0]
  offset_bounds: [[-40.0, 20.0], [-20.0, 40.0]]
  knee_bounds: [[20.0, 50.0], [-5.0, 40.0]]
# The closed-loop studies' default gaits (steer switch, evolve; docs/closed-loop.md), fastest
# first: the fast amble of docs/fidelity.md, then the slow crawl that steers.
loop_gaits:
  - [45, 40, 50, 5, -5, 15, 11]
  - [30, 30, 40, 10, -5, 10, 8]
# Webots' position control of the ERS-7 leg motors (AiboErs7.proto, WbMotor): P is Webots'
# default controlPID; maxVelocity J1, J3; maxTorque. The stiff tracker stands in for ODE's
# velocity motor.
servo:
  p: 10.0
  max_velocity: [2.8143, 2.8361]
  max_torque: 5.4542
  track_kp: 100.0
  track_kv: 2.0
# Webots' default ContactProperties at its default basicTimeStep (physics.contact: webots).
contact_webots: {soft_cfm: 0.001, soft_erp: 0.2, basic_timestep_s: 0.032}
# The Webots proto's shin bounding objects (physics.paw: webots), in the shin frame: type,
# size, pos, pitch about y (rad; null: a cylinder with its axis along y).
paw_shapes:
  fore:
    - {type: sphere, size: [0.017], pos: [-0.0019, 0.0, -0.0600], pitch: 0.0}
    - {type: cylinder, size: [0.009, 0.0075], pos: [0.0090, 0.0, -0.0660], pitch: null}
    - {type: box, size: [0.0175, 0.0185, 0.023], pos: [-0.0040, 0.0, -0.0400], pitch: -0.2264}
  hind:
    - {type: sphere, size: [0.017], pos: [0.012972, 0.0, -0.06453], pitch: 0.0}
    - {type: box, size: [0.0175, 0.0185, 0.040], pos: [0.0045885, 0.0, -0.0290], pitch: -0.057204}
# The closed loop's real senses (loop/senses.py, docs/closed-loop.md#real-senses; used only
# when a study asks for them). Sony publishes no noise figures for the ERS-7's 3-axis
# acceleration sensor, and the ERS-7 has no gyroscope: these are named assumptions of period
# MEMS parts. Accelerometer: the ADXL202's typical noise floor, 500 ug/sqrt(Hz) (Analog
# Devices ADXL202/ADXL210 data sheet, rev. B, 1999) = 4.90e-3 (m/s^2)/sqrt(Hz). Gyroscope
# (the rate noise of the attitude the controller reads): the ADXRS150's 0.05 (deg/s)/sqrt(Hz)
# (Analog Devices ADXRS150 data sheet, 2002). One sample (30 ms) of latency and 2 % paw-switch
# dropouts: assumptions (OPEN-R is said to batch sensor frames by 32 ms; not verified).
senses:
  accelerometer_noise_density: 4.90e-3
  gyro_noise_density: 0.05
  latency_samples: 1
  contact_dropout: 0.02
  dropout_mode: miss
  source: "assumption: ADXL202 500 ug/sqrt(Hz), ADXRS150 0.05 deg/s/sqrt(Hz); 1 sample, 2 % dropouts"
