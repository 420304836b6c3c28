"""Every registered algorithm through the one generation step (the evosax pattern: one
parametrised test over the registry): static shapes, one trace, a best-so-far that never gets
worse, feasible candidates, lax.scan equal to the loop, and randomised worlds through the
physics."""

import collections
import importlib.util

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait import config as config_lib
from mjx_gait.opt import optimizer
from mjx_gait.sim import genome
from mjx_gait.evaluate import EvalResult, WorldSpread, make_evaluate_fn, make_timing

_NO_EVOSAX = pytest.mark.skip(reason="cmaes needs evosax: pip install -e '.[compare]'")
ALGORITHMS = tuple(
    pytest.param(n, marks=_NO_EVOSAX)
    if n == "cmaes" and importlib.util.find_spec("evosax") is None else n
    for n in optimizer.REGISTRY)
SMALL = ["ga.population=6", "ga.elite=2", "seeds=2",
         "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1],[0.4,0.3,0.3]]"]
Details = collections.namedtuple("Details", "fallen")


def fake_evaluate(params, genomes, world_key=None):
    """A smooth stand-in for the physics: faster with A_FL and w_sw, shakier with w_sw; falls
    when A_HL > 50. With a world key, velocity is scaled by a per-generation factor."""
    u = (genomes - genome.LOWER) / (genome.UPPER - genome.LOWER)
    scale = 1.0 if world_key is None else jax.random.uniform(world_key, (), minval=0.5)
    obj = jnp.stack([0.2 + u[:, 6] + 0.1 * u[:, 2], params * scale * u[:, 0] * u[:, 6],
                     60.0 * (1.0 - u[:, 0]) + 5.0 * u[:, 3]], 1)
    spread = None if world_key is None else WorldSpread(
        jnp.zeros_like(obj), obj, jnp.zeros(obj.shape[:1]))
    return EvalResult(obj, Details(genomes[:, genome.A_HL] > 50), spread)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALGORITHMS)
def test_every_algorithm_runs_the_one_generation_step(name):
    chex.clear_trace_counter()  # parametrised: the same step function per algorithm
    cfg = config_lib.apply_overrides({}, SMALL + [f"algorithm={name}"])
    step = optimizer.make_generation_step(cfg, fake_evaluate, shard=False)
    jitted = jax.jit(chex.assert_max_traces(step, n=1))
    carry0 = optimizer.init_carry(cfg)
    params = jnp.float32(100.0)
    carry, bests = carry0, []
    for g in range(4):
        carry, m = jitted(params, carry, optimizer.generation_key(cfg, g))
        bests.append(np.asarray(carry.best.fitness))
        num_c = np.asarray(m["evaluated_objectives"]).shape[1]
        assert num_c == 4 * 6  # every algorithm spends W x P evaluations a seed
    assert np.all(np.diff(np.stack(bests), axis=0) <= 0)  # the best never gets worse
    assert np.all(np.isfinite(bests[-1]))
    assert jax.tree.structure(carry) == jax.tree.structure(carry0)
    assert np.all(genome.is_feasible(np.asarray(carry.best.genome).reshape(-1, 7)))
    # the best's fx is that of its objectives on its weight vector (the paper's Tchebycheff)
    fit = optimizer.make_fitness(cfg)
    np.testing.assert_allclose(
        np.asarray(fit(carry.best.objectives, jnp.asarray(cfg.weight_matrix())[None])),
        np.asarray(carry.best.fx), rtol=1e-5)
    keys = jnp.stack([optimizer.generation_key(cfg, g) for g in range(4)])
    scanned, _ = jax.jit(lambda c: jax.lax.scan(lambda cc, k: step(params, cc, k), c, keys))(
        carry0)
    chex.assert_trees_all_close(scanned, carry, rtol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALGORITHMS)
def test_every_algorithm_runs_on_randomised_worlds(name):
    """eval.worlds with a friction range through MuJoCo C: the best's spread is kept, and the
    same generation key gives the same worlds and scores."""
    cfg = config_lib.apply_overrides({}, [
        f"algorithm={name}", "ga.population=4", "ga.elite=1", "eval.seconds=0.3",
        "physics.backend=mujoco", "scalarize.weights=[[0,1,0],[0,0,1]]", "eval.worlds=2",
        "eval.randomize={friction: [0.5, 1.2]}"])
    fn, params = make_evaluate_fn(make_timing(0.3), "mujoco", worlds=cfg.world_spec())
    step = jax.jit(optimizer.make_generation_step(cfg, fn, shard=False))
    carry = optimizer.init_carry(cfg)
    for g in range(2):
        key = optimizer.generation_key(cfg, g)
        new, m = step(params, carry, key)
        again, _ = step(params, carry, key)
        chex.assert_trees_all_equal(new.best, again.best)
        carry = new
    spread = np.asarray(carry.best.spread)
    assert spread.shape == (1, 2, 7) and np.all(np.isfinite(spread))
    assert np.all(np.isfinite(np.asarray(m["best_fx"])))
