# go1lite: a Go1-class quadruped (12.7 kg, 0.38 m trunk), its MJCF written from Unitree Go1's
# published dimensions, masses, joint and torque limits (docs/robots.md gives the sources).
name: go1lite
description: Go1-class dog, 12.7 kg; hip pitch and knee per leg, knees bending backward, abduction fixed
mjcf: go1lite.xml
body_length_m: 0.3762         # trunk length (m)
timestep_s: 0.002
joints:
  LF: [LF_thigh_joint, LF_calf_joint]
  RF: [RF_thigh_joint, RF_calf_joint]
  LH: [LH_thigh_joint, LH_calf_joint]
  RH: [RH_thigh_joint, RH_calf_joint]
actuators:
  LF: [LF_thigh, LF_calf]
  RF: [RF_thigh, RF_calf]
  LH: [LH_thigh, LH_calf]
  RH: [RH_thigh, RH_calf]
# model angle = sign x CPG angle. Unitree's thigh is positive backward: fore -1 (the CPG's
# fore hip is positive forward), hind +1 (positive backward in both). The calf is negative
# when it flexes: -1.
signs:
  LF: [-1, -1]
  RF: [-1, -1]
  LH: [1, -1]
  RH: [1, -1]
paws: {LF: LF_foot, RF: RF_foot, LH: LH_foot, RH: RH_foot}
imu_site: imu
trunk: trunk
sensors:
  accelerometer: imu_acc
  com: com
  torso_pos: torso_pos
  torso_quat: torso_quat
  paw_pos: {LF: LF_paw_pos, RF: RF_paw_pos, LH: LH_paw_pos, RH: RH_paw_pos}
  touch: {LF: LF_touch, RF: RF_touch, LH: LH_touch, RH: RH_touch}
  imu_vel: imu_vel
  joint_frc: [LF_thigh_frc, LF_calf_frc, RF_thigh_frc, RF_calf_frc, LH_thigh_frc, LH_calf_frc, RH_thigh_frc, RH_calf_frc]
  joint_vel: [LF_thigh_vel, LF_calf_vel, RF_thigh_vel, RF_calf_vel, LH_thigh_vel, LH_calf_vel, RH_thigh_vel, RH_calf_vel]
# CPG signs: fore hip -45 (thigh 45 deg back), hind hip +45 (45 deg back), knees flexed 85 deg:
# feet under the hips, trunk ~0.31 m up (Go1's stand: thigh 0.8, calf -1.5 rad).
stand_deg: {fore: [-45.0, 85.0], hind: [45.0, 85.0]}
settle: {ramp_s: 0.5, hold_s: 0.25}
# trunk origin (hip-axis height, ~0.31 m standing) below 0.14 m: the trunk box (half height
# 0.057 m) is close to the floor, the legs folded; tilt beyond 45 deg.
fall: {height_m: 0.14, tilt_deg: 45.0}
# From the joint ranges (MJCF): O +- A/2 inside the hip's, K .. K + A/2 inside the knee's;
# and in stance the shank's pitch (thigh + calf angle, the model's, 0: vertical, negative: foot
# ahead of the knee; standing -40) inside [-70, 20] deg, so that the foot stays well below the
# knee: without it the optimiser found gaits that walk on their fore knees.
genome:
  rule: joint_limits
  amplitude_max: 60.0
  w_sw: [1.0, 12.0]
  shank_deg: [-70.0, 20.0]
# The closed-loop studies' default gaits (steer switch, evolve; docs/closed-loop.md), fastest
# first: both swing about the stand (offsets -45 / +45, knees 85), a fast crawl (A 30, w_sw 9)
# and a slow one (A 20, w_sw 6); on the flat floor, 12 s in the closed loop: ~110 and ~45 mm/s,
# upright (docs/closed-loop.md#on-any-robot).
loop_gaits:
  - [30, 30, 85, 85, -45, 45, 9]
  - [20, 20, 85, 85, -45, 45, 6]
# physics.servo: webots on this robot: the same rate-limited P control with Go1's motor
# limits (max velocity thigh 30.1, calf 20.06 rad/s; torque 23.7, 35.55 N m), a faster P
# (20 /s) and a tracker scaled to the 8x heavier legs.
servo:
  p: 20.0
  max_velocity: [30.1, 20.06]
  max_torque: [23.7, 35.55]
  track_kp: 300.0
  track_kv: 6.0
contact_webots: {soft_cfm: 0.001, soft_erp: 0.2, basic_timestep_s: 0.032}
# The closed loop's real senses (loop/senses.py, docs/closed-loop.md#real-senses). Unitree
# does not publish the Go1's IMU part: a named assumption of a current Bosch consumer MEMS IMU,
# the BMA280 accelerometer (120 ug/sqrt(Hz) = 1.18e-3 (m/s^2)/sqrt(Hz)) and the BMG160 gyroscope
# (0.014 (deg/s)/sqrt(Hz)), as Bosch's CISS manual lists them; one sample of latency and 2 %
# foot-contact dropouts: assumptions.
senses:
  accelerometer_noise_density: 1.18e-3
  gyro_noise_density: 0.014
  latency_samples: 1
  contact_dropout: 0.02
  dropout_mode: miss
  source: "assumption: Bosch BMA280 120 ug/sqrt(Hz), BMG160 0.014 deg/s/sqrt(Hz); 1 sample, 2 % dropouts"
