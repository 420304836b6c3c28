# NSGA-II on the paper's problem at the paper sweep's budget (570 gaits x 50 generations);
# results.csv still lists, per T1..T19, the evaluated gait with the best Tchebycheff value.
name: nsga2
algorithm: nsga2      # one NSGA-II of population 30 x 19 = 570 per seed: the paper sweep's budget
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
scalarize:
  weights: auto        # the paper's T1..T19 for its objectives, else a simplex lattice
  # reference: per objective on m = sign x value; default the registry's (the paper's
  # F = [0, -150, -65] for vibration, velocity, wsm)
