"""Tests of mjx_gait.opt.cmaes (evosax's CMA-ES per weight vector): a quadratic per weight vector,
the box, determinism, and `python -m mjx_gait.run --set algorithm=cmaes` with resume."""


import jax
import jax.numpy as jnp
import numpy as np
import pytest

pytest.importorskip("evosax", reason="CMA-ES needs evosax: pip install -e '.[compare]'")

from mjx_gait.opt import cmaes  # noqa: E402
from mjx_gait import config as config_lib  # noqa: E402
from mjx_gait.opt import algorithm  # noqa: E402
from mjx_gait.sim import genome  # noqa: E402


W, P, GENS = 3, 10, 60
# One optimum per weight vector, in box units; the third lies outside the box in genes 0 and 6,
# so its constrained optimum is on the bounds.
CENTRES = np.array([[0.2] * 7, [0.7, 0.4, 0.5, 0.6, 0.3, 0.5, 0.8],
                    [1.3, 0.5, 0.5, 0.5, 0.5, 0.5, -0.4]], np.float32)
SPAN = genome.UPPER - genome.LOWER


def _quadratic(x):
    """(W, P, 7) genomes -> (W, P): squared distance, in box units, to each run's centre."""
    u = (x - genome.LOWER) / SPAN
    return jnp.sum((u - CENTRES[:, None]) ** 2, -1)


def _optimise(seed, generations=GENS, sigma=0.3):
    strategy = cmaes.make_strategy(P)
    keys = jax.random.split(jax.random.key(seed), W)
    state = jax.vmap(lambda k: cmaes.init(k, strategy, sigma))(keys)
    ident = lambda x: x  # noqa: E731  box only: the optimum of run 3 is on the box, not eq. 4

    def step(s, k):
        k1, k2 = jax.random.split(k)
        x, u, s = jax.vmap(lambda kk, ss: cmaes.ask(kk, ss, strategy, sigma, repair_fn=ident))(
            jax.random.split(k1, W), s)
        f = _quadratic(x)
        s = jax.vmap(lambda kk, ss, uu, ff: cmaes.tell(kk, ss, strategy, uu, ff, sigma))(
            jax.random.split(k2, W), s, u, algorithm.effective_fitness(f))
        return s, (x, f)

    state, (xs, fs) = jax.jit(lambda s, ks: jax.lax.scan(step, s, ks))(
        state, jax.random.split(jax.random.key(seed + 1000), generations))
    return state, np.asarray(xs), np.asarray(fs)


@pytest.mark.slow
@pytest.mark.xla_sensitive
def test_improves_a_quadratic_per_weight_vector_inside_the_box():
    state, xs, fs = _optimise(0)
    assert xs.shape == (GENS, W, P, 7)
    first, last = fs[0].min(-1), fs[-1].min(-1)
    # the constrained optimum: centre clipped to the box; its value is the clipped-off part
    opt = np.sum((np.clip(CENTRES, 0, 1) - CENTRES) ** 2, -1)
    assert np.all(last[:2] - opt[:2] < 1e-3), (first, last, opt)  # interior optima
    assert last[2] - opt[2] < 5e-3, (first, last, opt)  # the optimum on the bounds
    assert np.all(first - opt > 1e-2)  # the random start was not already there
    assert np.all(xs >= genome.LOWER) and np.all(xs <= genome.UPPER)  # every evaluated genome
    # the mean, as evaluated (clipped), is at the constrained optimum; it may leave the box
    # only where f is flat (genes 0 and 6 of run 3)
    mean = np.asarray(state.es.mean)
    np.testing.assert_allclose(np.clip(mean, 0, 1), np.clip(CENTRES, 0, 1), atol=0.05)
    assert np.all((mean[:2] >= 0) & (mean[:2] <= 1)) and np.all((mean[2, 1:6] >= 0) &
                                                                 (mean[2, 1:6] <= 1))
    assert np.all(np.asarray(state.generation) == GENS)


@pytest.mark.slow
def test_deterministic_for_a_seed():
    a, xa, fa = _optimise(3, generations=5)
    b, xb, fb = _optimise(3, generations=5)
    _, xc, _ = _optimise(4, generations=5)
    np.testing.assert_array_equal(xa, xb)
    for la, lb in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(la), np.asarray(lb))
    assert not np.allclose(xa, xc)


@pytest.mark.slow
def test_falls_and_nans_rank_last_and_repair_gives_feasible_genomes():
    strategy = cmaes.make_strategy(P)
    state = cmaes.init(jax.random.key(0), strategy)
    x, u, state = cmaes.ask(jax.random.key(1), state, strategy)
    assert bool(jnp.all(genome.is_feasible(x)))
    # a NaN and a fall must not steer the mean: give the best raw values to them
    f = jnp.arange(P, dtype=jnp.float32)
    fallen = jnp.zeros(P, bool).at[0].set(True)
    f = f.at[1].set(jnp.nan)
    eff = algorithm.effective_fitness(f, fallen)
    new = cmaes.tell(jax.random.key(2), state, strategy, u, eff)
    ref = cmaes.tell(jax.random.key(2), state, strategy, u, eff.at[0].set(1e7).at[1].set(2e7))
    np.testing.assert_allclose(np.asarray(new.es.mean), np.asarray(ref.es.mean), atol=1e-6)
    assert np.all(np.isfinite(np.asarray(new.es.mean)))
    # the carry keeps its types over a tell (one compile for the whole run)
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(new)):
        assert a.dtype == b.dtype and a.shape == b.shape and not getattr(b, "weak_type", False)


@pytest.mark.parametrize("override,key", [("cmaes.sigma=0", "cmaes.sigma"),
                                          ("cmaes.sigma=3", "cmaes.sigma"),
                                          ("cmaes.popsize=3", "cmaes.popsize")])
def test_bad_cmaes_config_names_the_key(override, key):
    with pytest.raises(config_lib.ConfigError) as e:
        config_lib.apply_overrides({}, [override])
    assert str(e.value).startswith(key + ":") and "\n" not in str(e.value)
