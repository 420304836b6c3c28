"""The paper's real-coded GA, one per (seed, weight vector): random start, tournament, SBX,
polynomial mutation, elitism.

Oliveira et al. §4-5: binary tournament, simulated binary crossover (probability 0.9),
polynomial mutation (probability 1/7 per gene), elitism of 3, population 30, 50 generations;
the operators are :mod:`mjx_gait.opt.operators`. Fitness is minimised. Generation 0 evaluates the
random population itself (the first :func:`ask` returns it); every later round breeds one
generation from the last told one::

    state = init(key, population)                  # fitness +inf, generation 0
    children = ask(key_g, state, params)           # (P, 7)
    state = tell(state, children, f(children))     # generation += 1

:func:`make` puts it behind the :class:`mjx_gait.opt.algorithm.Algorithm` interface.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_gait.opt import operators
from mjx_gait.opt.options import GAOptions  # noqa: F401 (the config's ga: section)
from mjx_gait.sim import genome
from mjx_gait.opt.algorithm import (Algorithm, Problem, effective_fitness, per_weight,
                                    split_runs, to_runs)
from mjx_gait.sim.genome import LOWER, UPPER


class GAState(NamedTuple):
    """GA state of one run (add leading batch axes for vmapped runs).

    Attributes:
      population: genomes, shape (P, 7), genome units.
      fitness: effective fitness of ``population``, shape (P,), minimised; +inf before the
        first :func:`tell`.
      generation: int32 scalar, number of :func:`tell` calls so far (0: not evaluated yet).
    """

    population: jax.Array
    fitness: jax.Array
    generation: jax.Array



def init(key, population, lower=LOWER, upper=UPPER, repair_fn=genome.repair):
    """A random, not yet evaluated, population.

    Args:
      key: a ``jax.random`` key.
      population: population size P (static Python int).
      lower: lower bounds, shape (7,).
      upper: upper bounds, shape (7,).
      repair_fn: maps (P, 7) box-feasible genomes to feasible ones.

    Returns:
      A :class:`GAState` with genomes uniform in the box then repaired, fitness +inf and
      generation 0. The first :func:`ask` returns this population so that it gets evaluated.
    """
    lower = jnp.asarray(lower, jnp.float32)
    upper = jnp.asarray(upper, jnp.float32)
    x = jax.random.uniform(key, (population, lower.shape[0]), jnp.float32, lower, upper)
    return GAState(
        population=repair_fn(x),
        fitness=jnp.full((population,), jnp.inf, jnp.float32),
        generation=jnp.zeros((), jnp.int32),
    )


def ask(key, state, params, lower=LOWER, upper=UPPER, repair_fn=genome.repair):
    """The next genomes to evaluate.

    Generation 0 (``state.generation == 0``, straight from :func:`init`): the initial
    population itself, unchanged. Later: :func:`mjx_gait.opt.operators.breed` on
    ``state.fitness`` (tournament, SBX, polynomial mutation, clip, ``repair_fn``).

    Args:
      key: a ``jax.random`` key.
      state: the current :class:`GAState`.
      params: :class:`mjx_gait.opt.operators.GAParams` (fields may be traced).
      lower: lower bounds, shape (7,).
      upper: upper bounds, shape (7,).
      repair_fn: maps (P, 7) box-feasible genomes to feasible ones.

    Returns:
      Children, shape (P, 7), feasible.
    """
    children = operators.breed(key, state.population, state.fitness, params, lower, upper,
                               repair_fn)
    return jnp.where(state.generation == 0, state.population, children)


def tell(state, children, fitness, elite=3, fallen=None):
    """Generational replacement with elitism.

    The children replace the population, except that the ``k``-th best old individual takes
    the slot of the ``k``-th worst child if it is strictly better (effective fitness,
    ``k = 1..elite``). Pairing the sorted elites with the reverse-sorted worst children this way
    keeps exactly the ``elite`` best of those ``2 * elite`` individuals (children win ties), and
    leaves every child in place when no elite is better. So the best fitness never gets worse,
    and on the first call (old fitness +inf) the evaluated children are all kept as they are.

    Args:
      state: the current :class:`GAState`.
      children: the genomes that were evaluated (normally from :func:`ask`), shape (P, 7).
      fitness: their raw fitness, shape (P,), minimised; NaN allowed.
      elite: number of elites (static Python int, ``0 <= elite <= P``).
      fallen: optional bool array (P,), True where the gait fell (see
        :func:`effective_fitness`).

    Returns:
      The next :class:`GAState`, generation incremented.
    """
    fit = effective_fitness(fitness, fallen).astype(state.fitness.dtype)
    num = fit.shape[0]
    if not 0 <= elite <= num:
        raise ValueError(f"elite must be in [0, {num}], got {elite}")
    if elite == 0:
        return GAState(children, fit, state.generation + 1)
    best_old = jnp.argsort(state.fitness, stable=True)[:elite]
    worst_new = jnp.argsort(-fit, stable=True)[:elite]
    take_old = state.fitness[best_old] < fit[worst_new]
    return GAState(
        population=children.at[worst_new].set(jnp.where(
            take_old[:, None], state.population[best_old], children[worst_new])),
        fitness=fit.at[worst_new].set(jnp.where(take_old, state.fitness[best_old], fit[worst_new])),
        generation=state.generation + 1,
    )


def make(problem: Problem, options: GAOptions) -> Algorithm:
    """``algorithm: tchebycheff_ga``: one GA per (seed, weight vector), population
    ``ga.population``, operators and elitism from ``ga`` (`options`)."""
    num_s, num_w = problem.seeds, problem.num_weights
    params, elite, num_p = operators.params_of(options), options.elite, options.population
    box = problem.box  # the robot's genome: bounds and repair

    def init_runs(key):
        keys = jax.random.split(key, num_s * num_w)
        return to_runs(jax.vmap(lambda k: init(k, num_p, *box))(keys), num_s, num_w)

    def ask_runs(key, state):
        children = per_weight(lambda k, s: ask(k, s, params, *box))(
            split_runs(key, num_s, num_w), state)  # (S, W, P, 7)
        return state, children.reshape(num_s, -1, problem.lower.size), ()

    def tell_runs(state, candidates, pending, scores):
        children = candidates.reshape(state.population.shape)
        fallen = scores.fallen.reshape(scores.fx.shape)
        return per_weight(lambda s, c, fi, fa: tell(s, c, fi, elite, fa))(
            state, children, scores.fx, fallen)

    return Algorithm(init_runs, ask_runs, tell_runs)
