# Settings of benchmarks/compare.py (not a mjx_gait.run config): six optimisers at equal
# evaluations, scored by hypervolume and per weight vector. Default budget: the first four took
# ~8 min on a 2-core CPU; MOEA/D and CMA-ES add about a GA run each.
#   python benchmarks/compare.py experiments/compare.yaml
# The paper's budget (per seed 50 generations x 19 x 30 gaits of 12 s):
#   python benchmarks/compare.py --seconds 12 --generations 50 --population-per-weight 30 --seeds 3
#       --algorithms ga,nsga2,moead,cmaes
seed: 0
seeds: 2                    # independent runs of each algorithm
seconds: 4                  # measured gait duration of one evaluation (s)
generations: 10             # every algorithm: generations x 19 x population_per_weight gaits
population_per_weight: 12   # scalarised GAs: 19 weight vectors x this; NSGA-II: P = 19 x this
backend: auto               # physics: auto (MJX on GPU, MuJoCo C on CPU), mjx or mujoco
algorithms: [tchebycheff, normalized, nsga2, pymoo, moead, cmaes]
normalize: initial          # normalised Tchebycheff ideal/nadir: initial (estimated per seed
                            # from the evaluated initial population) or defaults
