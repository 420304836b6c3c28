"""The optimiser as a pure function: its state and one generation step.

One generation = ask (tournament, SBX, polynomial mutation, clip, repair) for every seed x
weight vector, one flat batch of S x W x P genomes through the physics, the scalarised value
f(x) per weight vector (the paper's Tchebycheff, or the normalised one), tell (elitism), and
the best gait so far per (seed, weight vector). `step(eval_params, carry, key) -> (carry,
metrics)` is pure and jitted once; :mod:`mjx_gait.run` loops over it, :mod:`mjx_gait.rundir`
checkpoints it. Importable without the CLI:

    >>> carry = optimizer.init_carry(cfg)
    >>> step = jax.jit(optimizer.make_generation_step(cfg, evaluate_fn))
    >>> carry, metrics = step(eval_params, carry, optimizer.generation_key(cfg, 0))

Shapes: S seeds, W weight vectors, P population, 7 genes; objectives (vibration g, velocity
mm/s, wsm mm) as reported.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import config as config_lib
from mjx_gait import cmaes, ga, genome, moead, normalize, nsga2, parallel, scalarize, worlds


class Best(NamedTuple):
    """Best individual found so far per (seed, weight vector)."""

    fitness: jax.Array  # (S, W) effective fitness
    fx: jax.Array  # (S, W) the scalarised value f(x) (Tchebycheff, plain or normalised)
    genome: jax.Array  # (S, W, 7)
    objectives: jax.Array  # (S, W, 3) vibration g, velocity mm/s, wsm mm
    # randomised worlds only (eval.randomize), else None (no leaves: checkpoints unchanged):
    # (S, W, 7) the best's spread over its worlds: std (3), worst (3), fall rate
    spread: jax.Array | None = None


class Carry(NamedTuple):
    """The optimiser's whole state between generations (what checkpoint.npz holds)."""

    # GA, CMA-ES: fields (S, W, ...); NSGA-II: (S, ...); MOEA/D: (S, W, P, ...)
    state: ga.GAState | nsga2.NSGA2State | moead.MOEADState | cmaes.CMAESState
    best: Best


def _empty_best(num_s: int, num_w: int, spread: bool = False) -> Best:
    return Best(
        fitness=jnp.full((num_s, num_w), jnp.inf, jnp.float32),
        fx=jnp.full((num_s, num_w), jnp.nan, jnp.float32),
        genome=jnp.zeros((num_s, num_w, genome.NUM_GENES), jnp.float32),
        objectives=jnp.full((num_s, num_w, 3), jnp.nan, jnp.float32),
        spread=jnp.full((num_s, num_w, 7), jnp.nan, jnp.float32) if spread else None,
    )


def init_carry(cfg: config_lib.Config) -> Carry:
    """The optimiser state of every (seed, weight vector) run, from `cfg.seed`.

    For `algorithm: nsga2` the `state` field is an `nsga2.NSGA2State` with leading axis S and
    population ga.population x W; for `moead` a `moead.MOEADState` with leading axis S
    (fields (S, W, P, ...)); for `cmaes` a `cmaes.CMAESState` with leading (S, W).
    """
    num_s, num_w = cfg.seeds, len(cfg.weight_matrix())
    key = jax.random.fold_in(jax.random.key(cfg.seed), 0)
    if cfg.algorithm == "nsga2":
        return Carry(nsga2.init_batch(key, num_s, cfg.ga.population * num_w),
                     _empty_best(num_s, num_w))
    if cfg.algorithm == "moead":
        return Carry(moead.init_batch(key, num_s, num_w, cfg.ga.population),
                     _empty_best(num_s, num_w))
    if cfg.algorithm == "cmaes":
        return Carry(cmaes.init_batch(key, num_s, num_w, cfg.ga.population, cfg.cmaes.sigma),
                     _empty_best(num_s, num_w))
    keys = jax.random.split(key, num_s * num_w)
    state = jax.vmap(lambda k: ga.init(k, cfg.ga.population))(keys)
    state = jax.tree.map(lambda a: a.reshape((num_s, num_w) + a.shape[1:]), state)
    return Carry(state, _empty_best(num_s, num_w, cfg.world_spec().active))


def generation_key(cfg: config_lib.Config, generation: int) -> jax.Array:
    """The key of one generation: a pure function of the seed, so a resumed run is identical."""
    return jax.random.fold_in(jax.random.key(cfg.seed), 1 + generation)


def make_fitness(cfg: config_lib.Config):
    """`fitness(objectives (..., 3), weights (..., 3)) -> (...)`, the scalar the GA minimises.

    The paper's Tchebycheff to `scalarize.reference`, or with `scalarize.normalized` the
    normalised one on the fixed `scalarize.ideal` / `scalarize.nadir`.
    """
    if cfg.scalarize.normalized:
        ideal = jnp.asarray(cfg.scalarize.ideal, jnp.float32)
        nadir = jnp.asarray(cfg.scalarize.nadir, jnp.float32)
        return lambda obj, w: normalize.normalized_tchebycheff(obj, w, ideal, nadir)
    reference = jnp.asarray(cfg.scalarize.reference, jnp.float32)
    return lambda obj, w: scalarize.tchebycheff(obj, w, reference)


def update_best(best: Best, fx, fallen, children, obj, spread=None):
    """Keeps, per (seed, weight vector), the best of `best` and this generation's gaits.

    fx, fallen: (S, W, P); children: (S, W, P, 7); obj: (S, W, P, 3); spread: (S, W, P, 7) or
    None (randomised worlds: std, worst, fall rate over the worlds).
    Returns the new Best and the generation's metrics.
    """
    eff = ga.effective_fitness(fx, fallen)
    i = jnp.argmin(eff, axis=-1)
    pick = lambda a: jnp.take_along_axis(  # noqa: E731
        a, i.reshape(i.shape + (1,) * (a.ndim - 2)), axis=2).squeeze(2)
    gen_eff = jnp.min(eff, axis=-1)
    better = gen_eff < best.fitness
    best = Best(
        fitness=jnp.where(better, gen_eff, best.fitness),
        fx=jnp.where(better, pick(fx[..., None])[..., 0], best.fx),
        genome=jnp.where(better[..., None], pick(children), best.genome),
        objectives=jnp.where(better[..., None], pick(obj), best.objectives),
        spread=None if spread is None else jnp.where(better[..., None], pick(spread),
                                                     best.spread),
    )
    ok = ~fallen & jnp.isfinite(fx)
    metrics = {
        "best_fx": best.fx,  # (S, W)
        "best_objectives": best.objectives,  # (S, W, 3)
        "mean_fx": jnp.sum(jnp.where(ok, fx, 0.0), -1) / jnp.maximum(jnp.sum(ok, -1), 1),
        "fallen_share": jnp.mean(fallen, -1),
    }
    return best, metrics


def make_generation_step(cfg: config_lib.Config, evaluate_fn, shard: bool = True):
    """`step(eval_params, carry, key) -> (carry, metrics)`, pure and jittable.

    Args:
      cfg: the run's configuration (static sizes, hyper-parameters, weights, algorithm).
      evaluate_fn: `fn(params, genomes (N, 7)) -> EvalResult` from `make_evaluate_fn`.
      shard: split the flat physics batch over all devices (`parallel.evaluate_batch`). The GA state
        (a few kB) stays replicated: every device runs the same ask/tell on it, so only the
        physics, which is >99 % of the work, is divided.

    Metrics: best_fx, best_objectives (S, W, ...), mean_fx, fallen_share (S, W), and every
    gait evaluated this generation: evaluated_objectives (S, M, 3), evaluated_fallen (S, M).
    """
    weights = jnp.asarray(cfg.weight_matrix())  # (W, 3)
    fitness = make_fitness(cfg)
    params = ga.GAParams(cfg.ga.crossover_prob, cfg.ga.mutation_prob, cfg.ga.eta_c, cfg.ga.eta_m)
    if cfg.algorithm == "nsga2":
        return _make_nsga2_step(cfg, evaluate_fn, shard, weights, fitness, params)
    if cfg.algorithm == "moead":
        return _make_moead_step(cfg, evaluate_fn, shard, weights, fitness, params)
    if cfg.algorithm == "cmaes":
        return _make_cmaes_step(cfg, evaluate_fn, shard, weights, fitness)
    elite = cfg.ga.elite
    over_runs = lambda f: jax.vmap(jax.vmap(f))  # noqa: E731  maps over (S, W)
    spec = cfg.world_spec()

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        num_s, num_w, num_p = state.fitness.shape
        keys = jax.random.split(key, num_s * num_w).reshape(num_s, num_w)
        children = over_runs(lambda k, s: ga.ask(k, s, params))(keys, state)  # (S, W, P, 7)
        # randomised worlds: the same K for every genome, a pure function of (seed, generation)
        wkey = worlds.world_key(cfg.seed, key, spec.resample) if spec.active else None
        res = parallel.evaluate_batch(evaluate_fn, eval_params,
                                      children.reshape(-1, genome.NUM_GENES), shard,
                                      world_key=wkey)
        obj = res.objectives.reshape(num_s, num_w, num_p, 3)
        fallen = res.details.fallen.reshape(num_s, num_w, num_p)
        spread = None if res.spread is None else jnp.concatenate(
            [res.spread.std, res.spread.worst, res.spread.fall_rate[:, None]], -1
        ).reshape(num_s, num_w, num_p, 7)
        fx = fitness(obj, weights[None, :, None, :])  # (S, W, P)
        state = over_runs(lambda s, c, fi, fa: ga.tell(s, c, fi, elite, fa))(
            state, children, fx, fallen)
        best, metrics = update_best(best, fx, fallen, children, obj, spread)
        metrics["evaluated_objectives"] = obj.reshape(num_s, -1, 3)
        metrics["evaluated_fallen"] = fallen.reshape(num_s, -1)
        return Carry(state, best), metrics

    return step


def _make_nsga2_step(cfg, evaluate_fn, shard, weights, fitness, params):
    """NSGA-II per seed (population ga.population x W); each weight vector's best is tracked
    over everything evaluated, so results.csv has the same rows as for the paper's GA."""
    inner = nsga2.make_nsga2_step(evaluate_fn, params, shard=shard)
    num_w = weights.shape[0]

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        state, m = inner(eval_params, state, key)
        obj, fallen = m["children_objectives"], m["children_fallen"]  # (S, P, 3), (S, P)
        num_s, num_p = fallen.shape
        fx = fitness(obj[:, None], weights[None, :, None, :])  # (S, W, P)
        wide = lambda a: jnp.broadcast_to(a[:, None], (num_s, num_w) + a.shape[1:])  # noqa: E731
        best, metrics = update_best(best, fx, wide(fallen), wide(m["children"]), wide(obj))
        metrics["evaluated_objectives"] = obj
        metrics["evaluated_fallen"] = fallen
        return Carry(state, best), metrics

    return step


def _make_moead_step(cfg, evaluate_fn, shard, weights, fitness, params):
    """MOEA/D per seed on the W weight vectors, sub-populations of ga.population
    (`mjx_gait.moead`); each weight vector's best is tracked over everything evaluated, as for
    NSGA-II (a child bred for one subproblem may be the best gait of another)."""
    num_w = weights.shape[0]
    nb = moead.neighbourhoods(np.asarray(weights), min(cfg.moead.neighbours, num_w))
    delta, n_r = cfg.moead.delta, cfg.moead.n_r

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        num_s, _, num_p, _ = state.population.shape
        k_ask, k_tell = jax.random.split(key)
        children, local = jax.vmap(lambda k, s: moead.ask(k, s, nb, params, delta))(
            jax.random.split(k_ask, num_s), state)  # (S, W, P, 7), (S, W, P)
        res = parallel.evaluate_batch(evaluate_fn, eval_params,
                                      children.reshape(-1, genome.NUM_GENES), shard)
        obj = res.objectives.reshape(num_s, num_w * num_p, 3)
        fallen = res.details.fallen.reshape(num_s, num_w * num_p)
        fx = fitness(obj[:, None], weights[None, :, None, :])  # (S, W_j, C)
        g = ga.effective_fitness(fx, fallen[:, None]).transpose(0, 2, 1).reshape(
            num_s, num_w, num_p, num_w)  # child (i, k) on subproblem j
        state = jax.vmap(lambda k, s, c, gg, lo: moead.tell(k, s, c, gg, nb, lo, n_r))(
            jax.random.split(k_tell, num_s), state, children, g, local)
        flat = children.reshape(num_s, num_w * num_p, genome.NUM_GENES)
        wide = lambda a: jnp.broadcast_to(a[:, None], (num_s, num_w) + a.shape[1:])  # noqa: E731
        best, metrics = update_best(best, fx, wide(fallen), wide(flat), wide(obj))
        metrics["evaluated_objectives"] = obj
        metrics["evaluated_fallen"] = fallen
        return Carry(state, best), metrics

    return step


def _make_cmaes_step(cfg, evaluate_fn, shard, weights, fitness):
    """One CMA-ES (evosax) per (seed, weight vector), population ga.population
    (`mjx_gait.cmaes`); bests per weight vector over its own evaluations, as for the GA."""
    strategy = cmaes.make_strategy(cfg.ga.population)
    sigma = cfg.cmaes.sigma
    over_runs = lambda f: jax.vmap(jax.vmap(f))  # noqa: E731  maps over (S, W)

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        num_s, num_w = state.generation.shape
        k_ask, k_tell = jax.random.split(key)
        split = lambda k: jax.random.split(k, num_s * num_w).reshape(num_s, num_w)  # noqa: E731
        children, samples, state = over_runs(lambda k, s: cmaes.ask(k, s, strategy, sigma))(
            split(k_ask), state)  # (S, W, P, 7), (S, W, P, 7)
        num_p = children.shape[2]
        res = parallel.evaluate_batch(evaluate_fn, eval_params,
                                      children.reshape(-1, genome.NUM_GENES), shard)
        obj = res.objectives.reshape(num_s, num_w, num_p, 3)
        fallen = res.details.fallen.reshape(num_s, num_w, num_p)
        fx = fitness(obj, weights[None, :, None, :])  # (S, W, P)
        state = over_runs(lambda k, s, u, e: cmaes.tell(k, s, strategy, u, e, sigma))(
            split(k_tell), state, samples, ga.effective_fitness(fx, fallen))
        best, metrics = update_best(best, fx, fallen, children, obj)
        metrics["evaluated_objectives"] = obj.reshape(num_s, -1, 3)
        metrics["evaluated_fallen"] = fallen.reshape(num_s, -1)
        return Carry(state, best), metrics

    return step


def best_over_seeds(carry: Carry):
    """Per weight vector, the seed whose best individual has the lowest effective fitness."""
    best = jax.tree.map(np.asarray, carry.best)
    s = np.argmin(best.fitness, axis=0)  # (W,)
    w = np.arange(best.fitness.shape[1])
    return best.objectives[s, w], best.fx[s, w], best.genome[s, w]
