# First use: all 19 weight vectors, a small GA and short evaluations; a few minutes on a
# 2-core CPU. Same structure as paper.yaml.
name: quick
seed: 0
seeds: 1
ga:
  population: 12
  generations: 10
  elite: 3
  crossover_prob: 0.9
  mutation_prob: 0.142857
  eta_c: 20
  eta_m: 20
eval:
  seconds: 4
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
scalarize:
  weights: auto        # the paper's T1..T19 for its objectives, else a simplex lattice
  # reference: per objective on m = sign x value; default the registry's (the paper's
  # F = [0, -150, -65] for vibration, velocity, wsm)
