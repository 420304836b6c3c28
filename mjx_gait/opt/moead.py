"""MOEA/D on the run's Tchebycheff weight vectors, as pure array operations.

Zhang & Li, "MOEA/D: A Multiobjective Evolutionary Algorithm Based on Decomposition", IEEE
TEC 11(6), 2007; Li & Zhang, "Multiobjective Optimization Problems With Complicated Pareto
Sets, MOEA/D and NSGA-II", IEEE TEC 13(2), 2009 (MOEA/D-DE: neighbour-mating probability
``delta`` and replacement limit ``n_r``).

The subproblems are the run's own W weight vectors, each with a sub-population of P (the
GA's 19 populations of 30, the paper's budget), coupled through neighbourhoods ``B(i)`` of the
T nearest weight vectors (:func:`neighbourhoods`): per SBX pair, with probability ``delta``
both parents from the pooled sub-populations of ``B(i)``, else from the whole population
(:func:`ask`); a child competes in at most ``n_r`` subproblems of its pool where it beats the
worst member, and every subproblem keeps its P best (:func:`tell`). docs/design.md gives the
reasons for this layout and for the defaults (:class:`MOEADOptions`); with P = 1 it is the
classic generational MOEA/D, which ``tests/test_moead.py`` compares with pymoo's.

**Scalarisation** is the caller's: :func:`tell` takes each child's effective fitness on every
subproblem, ``g[i, k, j]`` (child k of subproblem i scored with weight vector j), so the run
passes the same f(x) as to every algorithm (:func:`mjx_gait.opt.optimizer.make_fitness`), with
:func:`mjx_gait.opt.algorithm.effective_fitness` for falls and NaN. With a fixed reference the scalar of a member never changes, so the state stores it.
(The original MOEA/D moves its ideal point z* to the best seen; the paper's reference
F = (0, -150, -65) is fixed.)

Life cycle, as :mod:`mjx_gait.opt.ga` (generation 0 evaluates the random sub-populations)::

    state = init(key, W, P)
    nb = neighbourhoods(weights, T)
    for _ in range(num_generations):
        k_ask, k_tell = jax.random.split(key_g)
        children, neighbour = ask(k_ask, state, nb, ga_params, delta)  # (W, P, D), (W, P)
        g = effective fitness of children on every weight vector        # (W, P, W)
        state = tell(k_tell, state, children, g, nb, neighbour, n_r)
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait.opt import ga, operators
from mjx_gait.opt.options import MOEADOptions
from mjx_gait.sim import genome
from mjx_gait.opt.algorithm import Algorithm, Problem, effective_fitness
from mjx_gait.sim.genome import LOWER, UPPER

class MOEADState(NamedTuple):
    """MOEA/D state of one run (add leading batch axes for vmapped runs).

    Attributes:
      population: sub-populations, shape (W, P, D), genome units.
      fitness: effective fitness of member k of subproblem j on weight vector j, shape (W, P),
        minimised; +inf before the first :func:`tell`.
      generation: int32 scalar, number of :func:`tell` calls so far.
    """

    population: jax.Array
    fitness: jax.Array
    generation: jax.Array


def neighbourhoods(weights, size):
    """B(i): the indices of the ``size`` weight vectors nearest to each (itself first).

    Args:
      weights: (W, M) weight vectors (host array).
      size: T, static Python int, ``1 <= T <= W``.

    Returns:
      numpy int32 (W, T); ties broken by index (stable sort), so row i starts with i.
    """
    w = np.asarray(weights, np.float64)
    if not 1 <= size <= w.shape[0]:
        raise ValueError(f"neighbourhood size must be in [1, {w.shape[0]}], got {size}")
    d = np.linalg.norm(w[:, None, :] - w[None, :, :], axis=-1)
    d[np.arange(len(w)), np.arange(len(w))] = -1.0  # itself first even among duplicates
    return np.argsort(d, axis=1, kind="stable")[:, :size].astype(np.int32)


def init(key, num_weights, population, lower=LOWER, upper=UPPER, repair_fn=genome.repair):
    """W random, not yet evaluated, sub-populations of P.

    Args:
      key: a ``jax.random`` key.
      num_weights: W (static Python int).
      population: P per subproblem (static Python int).
      lower: lower bounds, shape (D,).
      upper: upper bounds, shape (D,).
      repair_fn: maps (N, D) box-feasible points to feasible ones.

    Returns:
      A :class:`MOEADState`: genomes uniform in the box then repaired, fitness +inf,
      generation 0. The first :func:`ask` returns them so that they get evaluated.
    """
    base = ga.init(key, num_weights * population, lower, upper, repair_fn)
    dim = base.population.shape[-1]
    return MOEADState(
        population=base.population.reshape(num_weights, population, dim),
        fitness=jnp.full((num_weights, population), jnp.inf, jnp.float32),
        generation=jnp.zeros((), jnp.int32),
    )


def _draw_pair(key, size):
    """Two distinct uniform indices in [0, size) (the same index when size is 1)."""
    k1, k2 = jax.random.split(key)
    a = jax.random.randint(k1, (), 0, size)
    b = (a + 1 + jax.random.randint(k2, (), 0, max(size - 1, 1))) % size
    return a, b


def ask(key, state, neighbours, ga_params=operators.GAParams(), delta=MOEADOptions.delta, lower=LOWER,
        upper=UPPER, repair_fn=genome.repair):
    """The next W x P genomes to evaluate, and which pairs mated in their neighbourhood.

    Generation 0: the initial sub-populations, unchanged (all flagged as neighbour-mated).
    Later: per subproblem i, ceil(P/2) pairs; per pair, with probability ``delta`` two
    distinct parents uniform over the T x P members of B(i), else over all W x P; SBX
    (``ga_params``), polynomial mutation, clip, ``repair_fn``; the last child is dropped for
    odd P.

    Args:
      key: a ``jax.random`` key.
      state: the current :class:`MOEADState`.
      neighbours: int32 (W, T) from :func:`neighbourhoods`.
      ga_params: :class:`mjx_gait.opt.operators.GAParams` (crossover/mutation settings).
      delta: neighbour-mating probability (may be traced).
      lower, upper: box bounds, shape (D,).
      repair_fn: maps box-feasible points to feasible ones.

    Returns:
      ``(children (W, P, D), neighbour bool (W, P))``: ``neighbour[i, k]`` is True when child
      k of subproblem i was bred from B(i) (its replacement pool is B(i)), False when from
      the whole population (pool: every subproblem).
    """
    pop = state.population
    num_w, num_p, dim = pop.shape
    nb = jnp.asarray(neighbours, jnp.int32)
    num_t = nb.shape[1]
    num_pairs = (num_p + 1) // 2
    flat = pop.reshape(num_w * num_p, dim)
    k_mode, k_nb, k_all, k_cx, k_mut = jax.random.split(key, 5)
    local = jax.random.uniform(k_mode, (num_w, num_pairs)) < delta
    draw = lambda k, n: jax.vmap(lambda kk: jnp.stack(_draw_pair(kk, n)))(  # noqa: E731
        jax.random.split(k, num_w * num_pairs)).reshape(num_w, num_pairs, 2)
    a_nb = draw(k_nb, num_t * num_p)  # index into the pool of B(i): neighbour a // P, member a % P
    idx_nb = nb[jnp.arange(num_w)[:, None, None], a_nb // num_p] * num_p + a_nb % num_p
    idx_all = draw(k_all, num_w * num_p)
    idx = jnp.where(local[..., None], idx_nb, idx_all)  # (W, pairs, 2) into flat
    pa = flat[idx[..., 0]].reshape(-1, dim)
    pb = flat[idx[..., 1]].reshape(-1, dim)
    ca, cb = operators.sbx_crossover(k_cx, pa, pb, lower, upper, ga_params.eta_c,
                                     ga_params.crossover_prob)
    children = jnp.concatenate([ca.reshape(num_w, num_pairs, dim),
                                cb.reshape(num_w, num_pairs, dim)], axis=1)[:, :num_p]
    children = operators.finish(k_mut, children.reshape(-1, dim), ga_params, lower, upper,
                                repair_fn).reshape(num_w, num_p, dim)
    neighbour = jnp.concatenate([local, local], axis=1)[:, :num_p]
    first = state.generation == 0
    return jnp.where(first, pop, children), neighbour | first


def tell(key, state, children, g, neighbours, neighbour, n_r=MOEADOptions.n_r):
    """Neighbourhood replacement with the ``n_r`` limit (module docstring).

    Generation 0 (``state.generation == 0``): each subproblem keeps its own evaluated children.
    Later: child c of subproblem i may replace in the subproblems j of its pool (B(i) if it
    was neighbour-mated, else all) where ``g[c, j] <`` the worst member fitness of j; if more
    than ``n_r``, ``n_r`` of them at random. Subproblem j keeps the P lowest of its members and
    of the children competing in it (stable: children first, then members).

    Args:
      key: a ``jax.random`` key (the random order of the pools).
      state: the current :class:`MOEADState`.
      children: the evaluated genomes, shape (W, P, D) (from :func:`ask`).
      g: their **effective** fitness on every subproblem, shape (W, P, W), minimised, no NaN
        (:func:`mjx_gait.opt.algorithm.effective_fitness`).
      neighbours: int32 (W, T) from :func:`neighbourhoods`.
      neighbour: bool (W, P) from :func:`ask`.
      n_r: the most subproblems a child competes in (static Python int, >= 1).

    Returns:
      The next :class:`MOEADState`, generation incremented.
    """
    num_w, num_p, dim = children.shape
    if n_r < 1:
        raise ValueError(f"n_r must be >= 1, got {n_r}")
    num_c = num_w * num_p
    g = jnp.asarray(g, jnp.float32)
    gc = g.reshape(num_c, num_w)
    home = jnp.repeat(jnp.arange(num_w), num_p)
    nb_mask = jnp.zeros((num_w, num_w), bool).at[
        jnp.arange(num_w)[:, None], jnp.asarray(neighbours)].set(True)
    pool = jnp.where(neighbour.reshape(num_c)[:, None], nb_mask[home], True)  # (C, W)
    worst = jnp.max(state.fitness, axis=1)  # (W,)
    beats = pool & (gc < worst[None, :])
    order_key = jnp.where(beats, jax.random.uniform(key, (num_c, num_w)), 2.0)
    rank = jnp.argsort(jnp.argsort(order_key, axis=1), axis=1)
    compete = beats & (rank < n_r)  # (C, W)

    # Per subproblem j: candidates [C children, P members]; sort by (value, class) with class
    # 0 for competing children, 1 for members, 2 for the others (never above a member).
    flat = children.reshape(num_c, dim)

    def survive(j):
        vals = jnp.concatenate([jnp.where(compete[:, j], gc[:, j], jnp.inf), state.fitness[j]])
        cls = jnp.concatenate([jnp.where(compete[:, j], 0, 2), jnp.ones((num_p,), jnp.int32)])
        keep = jnp.lexsort((cls, vals))[:num_p]
        genomes = jnp.concatenate([flat, state.population[j]])[keep]
        return genomes, vals[keep]

    pop_new, fit_new = jax.vmap(survive)(jnp.arange(num_w))
    own = jnp.take_along_axis(g, jnp.arange(num_w)[:, None, None], axis=2)[..., 0]  # (W, P)
    first = state.generation == 0
    return MOEADState(
        population=jnp.where(first, children, pop_new),
        fitness=jnp.where(first, own, fit_new),
        generation=state.generation + 1,
    )


def init_batch(key, seeds, num_weights, population, lower=LOWER, upper=UPPER,
               repair_fn=genome.repair):
    """S independent MOEA/D states, leading axis S (fields (S, W, P, ...))."""
    keys = jax.random.split(key, seeds)
    return jax.vmap(lambda k: init(k, num_weights, population, lower, upper, repair_fn))(keys)


def make(problem: Problem, ga_options, options: MOEADOptions) -> Algorithm:
    """``algorithm: moead``: one MOEA/D per seed on the W weight vectors, sub-populations of
    ``ga.population`` (`ga_options`, with its operators), T = min(moead.neighbours, W),
    ``moead.delta``, ``moead.n_r`` (`options`); shared: a child bred for one subproblem may
    be the best gait of another."""
    weights = problem.weights
    num_s, num_w, num_p = problem.seeds, problem.num_weights, ga_options.population
    nb = neighbourhoods(weights, min(options.neighbours, num_w))
    params, delta, n_r = operators.params_of(ga_options), options.delta, options.n_r
    box = problem.box

    def ask_seeds(key, state):
        k_ask, k_tell = jax.random.split(key)
        children, local = jax.vmap(lambda k, s: ask(k, s, nb, params, delta, *box))(
            jax.random.split(k_ask, num_s), state)  # (S, W, P, 7), (S, W, P)
        return state, children.reshape(num_s, num_w * num_p, -1), (local, k_tell)

    def tell_seeds(state, candidates, pending, scores):
        local, k_tell = pending
        g = effective_fitness(scores.fx, scores.fallen[:, None]).transpose(0, 2, 1).reshape(
            num_s, num_w, num_p, num_w)  # child (i, k) on subproblem j
        return jax.vmap(lambda k, s, c, gg, lo: tell(k, s, c, gg, nb, lo, n_r))(
            jax.random.split(k_tell, num_s), state, candidates.reshape(state.population.shape),
            g, local)

    return Algorithm(lambda key: init_batch(key, num_s, num_w, num_p, *box), ask_seeds,
                     tell_seeds, shared=True)
