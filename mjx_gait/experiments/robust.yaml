# Robust sweep (issue 16, docs/robust.md): the paper's GA on T2 and T16 only, every genome
# scored over K = 8 randomised worlds (new worlds every generation), optimising the bad-side
# 10 % quantile over the worlds. The other settings are experiments/paper.yaml's.
name: robust
seed: 0
seeds: 1
ga:
  population: 30
  generations: 5       # what fitted in ~45 min of a shared 2-core CPU at 12 s gaits (docs/robust.md)
  elite: 3
  crossover_prob: 0.9
  mutation_prob: 0.142857
  eta_c: 20
  eta_m: 20
eval:
  seconds: 12
  worlds: 8
  randomize:
    friction: [0.5, 1.2]      # paw-floor sliding friction coefficient
    mass_scale: [0.9, 1.1]    # x trunk mass and inertia
    servo_scale: [0.8, 1.2]   # x servo kp and torque limit
    roughness_mm: 5           # floor node heights uniform in [-5, 0] mm, 2 cm grid
  aggregate: quantile
  quantile: 0.1
  fall_rule: any
  resample: generation
physics:
  backend: mujoco
  paw: webots
  servo: webots
  contact: mujoco
measure:
  wsm: contact
  accelerometer: webots
cpg:
  knee_lift: amplitude
scalarize:
  # T2 (velocity only) and T16 (equal weights) of the paper's table; W1 = T2, W2 = T16
  weights: [[0, 1, 0], [0.333333, 0.333333, 0.333334]]
  reference: [0, -150, -65]
