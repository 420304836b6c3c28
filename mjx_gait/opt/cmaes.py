"""CMA-ES per weight vector on the gene box, through evosax.

Hansen & Ostermeier, ECJ 9(2), 2001; Hansen, "The CMA Evolution Strategy: A Tutorial",
arXiv:1604.00772. The strategy is evosax's ``CMA_ES`` (Lange, GECCO 2023); this module puts it
on the gait problem: one CMA-ES per (seed, weight vector), population P, minimising the run's
f(x), in box-normalised genes ``u = (x - lower) / (upper - lower)`` (initial mean uniform in
the box, step ``sigma`` box widths). A sample is clipped and repaired before it is evaluated;
CMA-ES is told the unclipped sample with that f(x) (docs/design.md says why, and which two
alternatives failed). Every generation is ask, evaluate, tell::

    strategy = make_strategy(P)
    state = init(key, strategy, sigma)
    genomes, samples, state = ask(k1, state, strategy)  # (P, 7) genome units, (P, 7) u
    state = tell(k2, state, strategy, samples, effective_fitness(f(genomes)))

:func:`init`, :func:`ask` and :func:`tell` are pure; :func:`make` vmaps them over seeds and
weight vectors (the ``strategy`` object is static: the closure of the step).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from mjx_gait.sim import checks, genome
from mjx_gait.opt.options import CMAESOptions
from mjx_gait.opt.algorithm import Algorithm, Problem, effective_fitness, per_weight, split_runs
from mjx_gait.sim.genome import LOWER, UPPER

class CMAESState(NamedTuple):
    """CMA-ES state of one run (add leading batch axes for vmapped runs).

    Attributes:
      es: evosax's ``CMA_ES`` state, a pytree (flax dataclass) of arrays: ``mean`` (D,) and
        the paths, covariance ``C`` (D, D) and step size ``std`` in box-normalised units.
      generation: int32 scalar, number of :func:`tell` calls so far.
    """

    es: Any
    generation: jax.Array


def make_strategy(population, num_dims=genome.NUM_GENES):
    """evosax's CMA-ES for ``population`` samples of ``num_dims`` genes (static; hashable).

    Raises:
      checks.MissingDependency: evosax is not installed (one line: what to install).
    """
    CMA_ES = checks.load("evosax.algorithms", "algorithm: cmaes").CMA_ES
    return CMA_ES(population_size=population, solution=jnp.zeros((num_dims,), jnp.float32))


def strategy_params(strategy, sigma=CMAESOptions.sigma):
    """The strategy's default parameters with initial step size ``sigma`` (box widths)."""
    return strategy.default_params.replace(std_init=jnp.asarray(sigma, jnp.float32))


def _strong(a, dtype=None):
    """``a`` as an array of a fixed (not weak) dtype, so the carry's types never change."""
    return jnp.array(a, dtype=jnp.asarray(a).dtype if dtype is None else dtype)


def _to_genome(u, lower, upper):
    lower = jnp.asarray(lower, jnp.float32)
    upper = jnp.asarray(upper, jnp.float32)
    return lower + u * (upper - lower)


def init(key, strategy, sigma=CMAESOptions.sigma):
    """A fresh CMA-ES: mean uniform in the box, step size ``sigma`` box widths.

    Args:
      key: a ``jax.random`` key.
      strategy: from :func:`make_strategy`.
      sigma: initial step size in box widths (may be traced).

    Returns:
      A :class:`CMAESState`, generation 0.
    """
    k_mean, k_init = jax.random.split(key)
    mean = jax.random.uniform(k_mean, (strategy.num_dims,), jnp.float32)
    es = strategy.init(k_init, mean, strategy_params(strategy, sigma))
    es = jax.tree.map(_strong, es)  # python scalars (counters) as typed arrays: checkpointable
    return CMAESState(es=es, generation=jnp.zeros((), jnp.int32))


def ask(key, state, strategy, sigma=CMAESOptions.sigma, lower=LOWER, upper=UPPER,
        repair_fn=genome.repair):
    """P samples and the feasible genomes evaluated for them.

    Args:
      key: a ``jax.random`` key.
      state: the current :class:`CMAESState`.
      strategy: from :func:`make_strategy`.
      sigma: the ``sigma`` of :func:`init` (evosax keeps it in its parameters).
      lower, upper: box bounds, shape (D,), genome units.
      repair_fn: maps box-feasible genomes to feasible ones.

    Returns:
      ``(genomes (P, D) genome units, clipped and repaired; samples (P, D) box-normalised,
      unclipped, to tell; state)``: the state carries the eigendecomposition evosax computed.
    """
    samples, es = strategy.ask(key, state.es, strategy_params(strategy, sigma))
    genomes = repair_fn(genome.clip(_to_genome(samples, lower, upper), lower, upper))
    return genomes, samples, state._replace(es=es)


def tell(key, state, strategy, samples, fitness, sigma=CMAESOptions.sigma):
    """Updates the distribution from the samples and the effective fitness of their genomes.

    Args:
      key: a ``jax.random`` key.
      state: the state returned by :func:`ask`.
      strategy: from :func:`make_strategy`.
      samples: (P, D) box-normalised samples from :func:`ask`.
      fitness: (P,) effective fitness of the genomes evaluated for them, minimised, no NaN
        (:func:`mjx_gait.opt.algorithm.effective_fitness`).
      sigma: the ``sigma`` of :func:`init`.

    Returns:
      The next :class:`CMAESState`, generation incremented.
    """
    es, _ = strategy.tell(key, samples, jnp.asarray(fitness, jnp.float32), state.es,
                          strategy_params(strategy, sigma))
    es = jax.tree.map(lambda new, old: _strong(new, old.dtype), es, state.es)
    return CMAESState(es=es, generation=state.generation + 1)


def init_batch(key, seeds, num_weights, population, sigma=CMAESOptions.sigma):
    """S x W independent CMA-ES states, fields with leading (S, W)."""
    strategy = make_strategy(population)
    keys = jax.random.split(key, seeds * num_weights)
    states = jax.vmap(lambda k: init(k, strategy, sigma))(keys)
    return jax.tree.map(lambda a: a.reshape((seeds, num_weights) + a.shape[1:]), states)


def make(problem: Problem, ga_options, options: CMAESOptions) -> Algorithm:
    """``algorithm: cmaes``: one CMA-ES per (seed, weight vector), population
    ``ga.population`` (`ga_options`), initial step size ``cmaes.sigma`` box widths
    (`options`), in the box ``problem.lower``..``problem.upper``."""
    num_s, num_w, num_p = problem.seeds, problem.num_weights, ga_options.population
    strategy, sigma = make_strategy(num_p), options.sigma
    box = problem.box

    def ask_runs(key, state):
        k_ask, k_tell = jax.random.split(key)
        children, samples, state = per_weight(
            lambda k, s: ask(k, s, strategy, sigma, *box))(
            split_runs(k_ask, num_s, num_w), state)  # (S, W, P, 7), (S, W, P, 7)
        return state, children.reshape(num_s, num_w * num_p, -1), (samples, k_tell)

    def tell_runs(state, candidates, pending, scores):
        samples, k_tell = pending
        eff = effective_fitness(scores.fx, scores.fallen.reshape(scores.fx.shape))
        return per_weight(lambda k, s, u, e: tell(k, s, strategy, u, e, sigma))(
            split_runs(k_tell, num_s, num_w), state, samples, eff)

    return Algorithm(lambda key: init_batch(key, num_s, num_w, num_p, sigma), ask_runs,
                     tell_runs)
