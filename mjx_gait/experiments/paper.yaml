# The paper's settings (Oliveira et al., §4-5): 19 Tchebycheff weight vectors T1..T19,
# population 30, 50 generations, 12 s evaluations, elitism 3, SBX 0.9, polynomial mutation 1/7.
# eta_c / eta_m are not given by the paper: 20 (docs/design.md#the-problem).
name: paper
seed: 0
seeds: 1
ga:
  population: 30
  generations: 50
  elite: 3
  crossover_prob: 0.9
  mutation_prob: 0.142857
  eta_c: 20
  eta_m: 20
eval:
  seconds: 12          # measured gait duration (s), after a 0.75 s settle
physics:
  backend: auto        # MJX on a GPU, MuJoCo C on a CPU
  timestep_ms: null    # null: the model's timestep (assets/ers7.xml)
  unroll: 1            # MJX inner-scan unroll (GPU latency knob)
  paw: webots          # the Webots proto's paw and shin collision shapes (docs/fidelity.md)
  servo: webots        # Webots' rate-limited P servo (v = 10 (target - q), <= 2.8 rad/s, 5.45 N m)
  contact: mujoco      # MuJoCo's default contact (Webots' soft contact: contact: webots)
measure:
  wsm: contact         # the paper's WSM: the polygon of the paws in contact (hull: all 4 paws)
  accelerometer: webots  # Webots' accelerometer: mean over each 30 ms (instant: MuJoCo's)
cpg:
  knee_lift: amplitude # knee flexion in swing = A/2 (fixed: cpg.knee_swing_deg)
scalarize:
  weights: auto        # the paper's T1..T19 for its objectives, else a simplex lattice
  # reference: per objective on m = sign x value; default the registry's (the paper's
  # F = [0, -150, -65] for vibration, velocity, wsm)
