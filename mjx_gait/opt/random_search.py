"""Random search: every generation, W x P fresh genomes per seed, uniform in the box and
repaired (:func:`mjx_gait.sim.genome.random_feasible`), with no memory beyond the best so far.

The baseline an optimiser has to beat at the same evaluations; shared, so each of a seed's
candidates competes for every weight vector's best (the generation step keeps the bests).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_gait.opt.algorithm import Algorithm, Problem


class RandomState(NamedTuple):
    """generation: int32 (S,), number of tell calls so far."""

    generation: jax.Array


def make(problem: Problem, options) -> Algorithm:
    """``algorithm: random``: S seeds x (W x ``ga.population``) uniform feasible genomes a
    generation (`options`: a :class:`mjx_gait.opt.ga.GAOptions`; the genome's own box)."""
    num_s, num_c = problem.seeds, problem.num_weights * options.population

    def init(key):
        return RandomState(jnp.zeros((num_s,), jnp.int32))

    def ask(key, state):
        draw = jax.vmap(lambda k: problem.space.random_feasible(k, num_c))
        return state, draw(jax.random.split(key, num_s)), ()

    def tell(state, candidates, pending, scores):
        return RandomState(state.generation + 1)

    return Algorithm(init, ask, tell, shared=True)
