name: paper-g12
algorithm: tchebycheff_ga
seed: 0
seeds: 1
ga:
  population: 30
  generations: 12
  elite: 3
  crossover_prob: 0.9
  mutation_prob: 0.142857
  eta_c: 20.0
  eta_m: 20.0
eval:
  seconds: 12.0
physics:
  backend: auto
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
  weights: paper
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
