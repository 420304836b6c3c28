name: robust
algorithm: tchebycheff_ga
seed: 0
seeds: 1
ga:
  population: 30
  generations: 5
  elite: 3
  crossover_prob: 0.9
  mutation_prob: 0.142857
  eta_c: 20.0
  eta_m: 20.0
eval:
  seconds: 12.0
  worlds: 8
  randomize:
    friction:
    - 0.5
    - 1.2
    mass_scale:
    - 0.9
    - 1.1
    servo_scale:
    - 0.8
    - 1.2
    roughness_mm: 5.0
  aggregate: quantile
  quantile: 0.1
  fall_rule: any
  resample: generation
physics:
  backend: mujoco
  timestep_ms: null
  unroll: 1
  paw: webots
  servo: webots
  contact: mujoco
measure:
  wsm: contact
  accelerometer: webots
cpg:
  knee_lift: amplitude
  knee_swing_deg: 30.0
scalarize:
  weights:
  - - 0.0
    - 1.0
    - 0.0
  - - 0.333333
    - 0.333333
    - 0.333334
  reference:
  - 0.0
  - -150.0
  - -65.0
  normalized: false
  ideal:
  - 0.0
  - -150.0
  - -65.0
  nadir:
  - 1.5
  - 0.0
  - 100.0
