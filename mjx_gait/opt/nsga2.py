"""NSGA-II on the gait problem: non-dominated sorting, crowding distance, elitist survival.

Deb, Pratap, Agarwal, Meyarivan, "A fast and elitist multiobjective genetic algorithm:
NSGA-II", IEEE TEC 6(2), 2002. Beyond the paper of Oliveira et al., which scalarises the three
gait objectives with 19 Tchebycheff weight vectors, this optimises them jointly: one population
of ``P`` (default 570, the paper's 19 x 30 evaluations a generation) approaches the whole
Pareto front at once.

Objectives are **minimised**, in the paper's space ``m = (f_a, -f_v, -f_wsm)`` (vibration g,
minus velocity mm/s, minus wide stability margin mm); :func:`minimised` maps the reported
(vibration, velocity, wsm) to it. The variation operators are the GA's own
(:func:`mjx_gait.opt.operators.sbx_crossover`, :func:`mjx_gait.opt.operators.polynomial_mutation`, then
:func:`mjx_gait.sim.genome.clip` and a repair), so the two optimisers differ only in selection.

Everything is pure ``jax.numpy`` with static shapes: the sort builds the full (N, N)
domination matrix and peels fronts in a ``lax.while_loop`` (O(N^2) memory and O(N^2) work per
front; N = 2P = 1140 is 1.3 M booleans), so ``ask``/``tell`` jit, vmap over seeds and run
inside ``lax.scan``.

Life cycle, as :mod:`mjx_gait.opt.ga` (generation 0 evaluates the random population)::

    state = init(key, population)
    for _ in range(num_generations + 1):
        key, sub = jax.random.split(key)
        children = ask(sub, state, params)             # generation 0: the initial population
        res = evaluate(children)
        state = tell(state, children, res.objectives, res.details.fallen)

Falls and broken rollouts: before sorting, a fallen gait's minimised objectives get
:data:`FALL_OFFSET` (1e6) added to every coordinate, and a gait with any non-finite objective
is put at :data:`INVALID_VALUE` (1e30) in every coordinate. Upright objectives are bounded far
below 1e6 (a few g, a few hundred mm/s and mm), so every upright gait dominates every fallen
one, and every finite one dominates an invalid one; among fallen gaits the ranking of their
objectives is kept. These are the rules of :func:`mjx_gait.opt.algorithm.effective_fitness`, per
coordinate.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mjx_gait.opt import ga, operators
from mjx_gait.sim import genome
from mjx_gait.opt.algorithm import Algorithm, Problem
from mjx_gait.sim.genome import LOWER, UPPER
from mjx_gait.opt.scalarize import minimised  # (f_a, -f_v, -f_wsm)

FALL_OFFSET = 1e6
"""Added to each minimised objective of a fallen gait before sorting (see module docstring)."""

INVALID_VALUE = 1e30
"""Every minimised objective of a gait with a NaN/inf objective, before sorting."""

DEFAULT_PARAMS = operators.GAParams()
"""The paper's operator settings: SBX 0.9 / eta_c 20, PM 1/7 per gene / eta_m 20."""

DEFAULT_POPULATION = 570
"""P: 19 weight vectors x 30, the evaluations a generation of the paper's Tchebycheff sweep."""


class NSGA2State(NamedTuple):
    """NSGA-II state of one run (add leading batch axes for vmapped runs).

    Attributes:
      population: genomes, shape (P, 7), genome units (degrees, rad/s).
      objectives: their minimised objectives ``m = (f_a, -f_v, -f_wsm)``, shape (P, 3),
        (g, mm/s, mm) as measured (no fall offset); +inf before the first :func:`tell`, NaN
        where a rollout broke.
      fallen: bool (P,), True where the gait fell (False before the first :func:`tell`).
      rank: int32 (P,), non-domination rank (0: first front) within the last merged
        parents + children set.
      crowding: float32 (P,), crowding distance within its front of that set (inf at the
        boundaries).
      generation: int32 scalar, number of :func:`tell` calls so far (0: not evaluated yet).
    """

    population: jax.Array
    objectives: jax.Array
    fallen: jax.Array
    rank: jax.Array
    crowding: jax.Array
    generation: jax.Array


def effective_objectives(m, fallen=None):
    """The minimised objectives the sort ranks by (fall offset, invalid rows; module docstring).

    Args:
      m: minimised objectives, shape (N, M).
      fallen: optional bool (N,), True where the gait fell.

    Returns:
      float32 (N, M), finite: ``m``, ``m + FALL_OFFSET`` where fallen, ``INVALID_VALUE``
      everywhere in a row with a non-finite entry.
    """
    m = jnp.asarray(m, jnp.float32)
    if fallen is not None:
        m = jnp.where(jnp.asarray(fallen)[:, None], m + FALL_OFFSET, m)
    bad = jnp.any(~jnp.isfinite(m), axis=-1, keepdims=True)
    return jnp.where(bad, jnp.float32(INVALID_VALUE), m)


def domination_matrix(m):
    """``d[i, j]``: point i Pareto-dominates point j (minimising).

    Args:
      m: objectives, shape (N, M), minimised, finite.

    Returns:
      bool (N, N): ``all(m_i <= m_j) and any(m_i < m_j)``; False on the diagonal and between
      duplicates.
    """
    a = m[:, None, :]
    b = m[None, :, :]
    return jnp.all(a <= b, axis=-1) & jnp.any(a < b, axis=-1)


def non_dominated_rank(m):
    """Fast non-dominated sort: the front index of every point.

    Front 0 is the set of points no other point dominates; front k those dominated only by
    points of fronts < k. Duplicates share a front. Peels one front per ``lax.while_loop``
    iteration (as many iterations as there are fronts).

    Args:
      m: objectives, shape (N, M), minimised, finite (see :func:`effective_objectives`).

    Returns:
      int32 (N,), 0-based ranks.
    """
    dom = domination_matrix(m).astype(jnp.float32)  # (N, N), dom[i, j]: i dominates j
    num = m.shape[0]

    def cond(c):
        _, remaining, _ = c
        return jnp.any(remaining)

    def body(c):
        rank, remaining, k = c
        # Dominators of j among the points still unranked (exact: counts <= N < 2^24).
        count = remaining.astype(jnp.float32) @ dom
        front = remaining & (count == 0)
        return jnp.where(front, k, rank), remaining & ~front, k + 1

    rank0 = jnp.zeros((num,), jnp.int32)
    rank, _, _ = jax.lax.while_loop(
        cond, body, (rank0, jnp.ones((num,), bool), jnp.zeros((), jnp.int32)))
    return rank


def crowding_distance(m, rank):
    """Crowding distance of every point within its front (Deb et al. 2002, §III-B).

    Per objective, the points of a front are sorted by that objective (ties by index); an
    interior point gets ``(next - previous) / (front max - front min)``, summed over the
    objectives. The first and last point of the order get inf, for every objective in which
    the front has a positive extent. So a front of one or two points is all inf, the extreme
    points of any front are inf, and an objective constant on a front (or a front of
    duplicates) adds nothing; the result is never NaN.

    Args:
      m: objectives, shape (N, M), minimised, finite.
      rank: int32 (N,), front index of each point (:func:`non_dominated_rank`).

    Returns:
      float32 (N,), >= 0, inf at front boundaries.
    """
    m = jnp.asarray(m, jnp.float32)
    num, num_obj = m.shape
    rank = jnp.asarray(rank, jnp.int32)
    idx = jnp.arange(num)
    fmin = jax.ops.segment_min(m, rank, num_segments=num)  # (N, M), row = front
    fmax = jax.ops.segment_max(m, rank, num_segments=num)
    extent = (fmax - fmin)[rank]  # (N, M), extent of each point's front
    size = jax.ops.segment_sum(jnp.ones((num,), jnp.int32), rank, num_segments=num)[rank]

    dist = jnp.zeros((num,), jnp.float32)
    for k in range(num_obj):
        # Grouped by front, sorted by objective k inside it (lexsort: last key is primary).
        order = jnp.lexsort((idx, m[:, k], rank))
        r_sorted = rank[order]
        v_sorted = m[order, k]
        prev_v = jnp.concatenate([v_sorted[:1], v_sorted[:-1]])
        next_v = jnp.concatenate([v_sorted[1:], v_sorted[-1:]])
        prev_r = jnp.concatenate([jnp.array([-1], jnp.int32), r_sorted[:-1]])
        next_r = jnp.concatenate([r_sorted[1:], jnp.array([-1], jnp.int32)])
        boundary = (prev_r != r_sorted) | (next_r != r_sorted)
        ext = extent[order, k]
        positive = ext > 0
        safe = jnp.where(positive, ext, 1.0)
        interior = jnp.where(positive, (next_v - prev_v) / safe, 0.0)
        contrib = jnp.where(boundary, jnp.where(positive, jnp.inf, 0.0), interior)
        dist = dist + jnp.zeros((num,), jnp.float32).at[order].set(contrib)
    return jnp.where(size <= 2, jnp.inf, dist)


def crowded_order(rank, crowding):
    """Indices sorting by rank ascending, then crowding descending, then index (stable).

    Args:
      rank: int (N,).
      crowding: float (N,), inf allowed.

    Returns:
      int32 (N,), a permutation: best first.
    """
    idx = jnp.arange(rank.shape[0])
    return jnp.lexsort((idx, -crowding, rank)).astype(jnp.int32)


def crowded_key(rank, crowding):
    """An integer-valued float key, minimised, equal exactly where (rank, crowding) are equal.

    It is the dense position in :func:`crowded_order`, so a tournament on it is Deb's
    crowded-comparison operator: lower rank wins, then larger crowding, exact ties at random
    (in :func:`mjx_gait.opt.operators.tournament_select`).

    Args:
      rank: int (N,).
      crowding: float (N,).

    Returns:
      float32 (N,), values 0..(number of distinct pairs - 1).
    """
    order = crowded_order(rank, crowding)
    r, c = rank[order], crowding[order]
    new = jnp.concatenate([jnp.array([False]), (r[1:] != r[:-1]) | (c[1:] != c[:-1])])
    dense_sorted = jnp.cumsum(new.astype(jnp.int32))
    return jnp.zeros(rank.shape, jnp.float32).at[order].set(dense_sorted.astype(jnp.float32))


def rank_and_crowding(m, fallen=None):
    """Non-dominated rank and crowding distance of a set of gaits.

    Args:
      m: minimised objectives (N, M), NaN allowed.
      fallen: optional bool (N,).

    Returns:
      ``(rank int32 (N,), crowding float32 (N,))`` on :func:`effective_objectives`.
    """
    eff = effective_objectives(m, fallen)
    rank = non_dominated_rank(eff)
    return rank, crowding_distance(eff, rank)


def survival(m, fallen, size):
    """NSGA-II environmental selection: the ``size`` best by rank, then crowding.

    Args:
      m: minimised objectives of the merged set, shape (N, M), NaN allowed.
      fallen: bool (N,).
      size: how many to keep (static Python int, <= N).

    Returns:
      ``(keep int32 (size,), rank int32 (N,), crowding float32 (N,))``: indices into the set,
      best first, and the rank and crowding of every point of the set.
    """
    rank, crowd = rank_and_crowding(m, fallen)
    return crowded_order(rank, crowd)[:size], rank, crowd


def init(key, population=DEFAULT_POPULATION, lower=LOWER, upper=UPPER,
         repair_fn=genome.repair, num_objectives=3):
    """A random, not yet evaluated population.

    Args:
      key: a ``jax.random`` key.
      population: P (static Python int).
      lower: lower bounds, shape (D,).
      upper: upper bounds, shape (D,).
      repair_fn: maps (P, D) box-feasible points to feasible ones (identity: ``lambda x: x``).
      num_objectives: M, columns of ``objectives`` (3 for the gait).

    Returns:
      An :class:`NSGA2State`, genomes uniform in the box then repaired, objectives +inf,
      generation 0.
    """
    base = ga.init(key, population, lower, upper, repair_fn)
    num_obj = num_objectives
    return NSGA2State(
        population=base.population,
        objectives=jnp.full((population, num_obj), jnp.inf, jnp.float32),
        fallen=jnp.zeros((population,), bool),
        rank=jnp.zeros((population,), jnp.int32),
        crowding=jnp.zeros((population,), jnp.float32),
        generation=jnp.zeros((), jnp.int32),
    )


def ask(key, state, params=DEFAULT_PARAMS, lower=LOWER, upper=UPPER, repair_fn=genome.repair):
    """The next P genomes to evaluate.

    Generation 0: the initial population itself. Later: P parents by binary tournament with
    the crowded-comparison operator (:func:`crowded_key`), then the GA's pairing, SBX,
    polynomial mutation, clip and ``repair_fn`` (:func:`mjx_gait.opt.operators.breed`).

    Args:
      key: a ``jax.random`` key.
      state: the current :class:`NSGA2State`.
      params: :class:`mjx_gait.opt.operators.GAParams` (fields may be traced).
      lower: lower bounds, shape (D,).
      upper: upper bounds, shape (D,).
      repair_fn: maps (P, D) box-feasible points to feasible ones.

    Returns:
      Children, shape (P, D).
    """
    children = operators.breed(key, state.population, crowded_key(state.rank, state.crowding),
                               params, lower, upper, repair_fn)
    return jnp.where(state.generation == 0, state.population, children)


def tell(state, children, objectives_reported, fallen=None, minimise=True):
    """Elitist survival: the best P of parents + children by rank, then crowding.

    Children come first in the merged set, so they win exact ties (and on generation 0, where
    the parents are unevaluated, +inf, they are all kept unless invalid).

    Args:
      state: the current :class:`NSGA2State`.
      children: the evaluated genomes, shape (P, D).
      objectives_reported: their objectives, shape (P, 3), (vibration g, velocity mm/s,
        wsm mm) as reported; with ``minimise=False`` already minimised (any M columns).
      fallen: optional bool (P,), True where the gait fell.
      minimise: map reported objectives to m (:func:`minimised`); False for a test problem
        whose objectives are already minimised.

    Returns:
      The next :class:`NSGA2State`, generation incremented.
    """
    num = children.shape[0]
    m_new = minimised(objectives_reported) if minimise else jnp.asarray(objectives_reported)
    m_new = m_new.astype(jnp.float32)
    fallen_new = jnp.zeros((num,), bool) if fallen is None else jnp.asarray(fallen, bool)
    pop = jnp.concatenate([children, state.population])
    m = jnp.concatenate([m_new, state.objectives])
    fl = jnp.concatenate([fallen_new, state.fallen])
    keep, rank, crowd = survival(m, fl, num)
    return NSGA2State(
        population=pop[keep],
        objectives=m[keep],
        fallen=fl[keep],
        rank=rank[keep],
        crowding=crowd[keep],
        generation=state.generation + 1,
    )


def init_batch(key, seeds, population=DEFAULT_POPULATION, lower=LOWER, upper=UPPER,
               repair_fn=genome.repair, num_objectives=3):
    """S independent NSGA-II states, leading axis S.

    Args:
      key: a ``jax.random`` key.
      seeds: S (static Python int).
      population: P (static Python int).
      num_objectives: M.

    Returns:
      :class:`NSGA2State` with fields of leading shape (S,).
    """
    keys = jax.random.split(key, seeds)
    return jax.vmap(lambda k: init(k, population, lower, upper, repair_fn, num_objectives))(keys)


def make(problem: Problem, options) -> Algorithm:
    """``algorithm: nsga2``: one NSGA-II per seed, population ``ga.population`` x W (the
    evaluations of the per-weight GAs), operators from ``ga`` (`options`, a
    :class:`mjx_gait.opt.ga.GAOptions`); ranks the M minimised objectives (reported x
    ``problem.signs``); shared: every child competes for every weight vector's best."""
    num_s, num_p = problem.seeds, options.population * problem.num_weights
    params, box = operators.params_of(options), problem.box
    signs = problem.signs

    def ask_seeds(key, state):
        children = jax.vmap(lambda k, s: ask(k, s, params, *box))(
            jax.random.split(key, num_s), state)
        return state, children, ()

    def tell_seeds(state, candidates, pending, scores):
        return jax.vmap(lambda s, c, o, f: tell(s, c, minimised(o, signs), f, minimise=False))(
            state, candidates, scores.objectives, scores.fallen)

    return Algorithm(lambda key: init_batch(key, num_s, num_p, *box,
                                            num_objectives=problem.num_objectives),
                     ask_seeds, tell_seeds, shared=True)
