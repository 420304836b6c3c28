# MOEA/D on the paper's 19 weight vectors at the paper sweep's budget (19 sub-populations of 30 =
# 570 gaits x 50 generations); results.csv lists, per T1..T19, the best evaluated gait.
name: moead
algorithm: moead      # subproblems T1..T19, a sub-population of ga.population = 30 each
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
moead:
  neighbours: 5        # T: a weight vector and its 4 nearest (capped at the number of weights)
  delta: 0.9           # probability of mating inside the neighbourhood (Li & Zhang 2009)
  n_r: 2               # the most subproblems one child may replace in (Li & Zhang 2009)
