"""Tests of mjx_gait.opt.ga: operators (tournament, SBX, PM), init/ask/tell, and a GA run."""

import collections
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mjx_gait.opt import algorithm, ga, operators
from mjx_gait.sim import genome
from mjx_gait.sim.genome import LOWER, UPPER

P = 30
D = genome.NUM_GENES
PARAMS = operators.GAParams()
SPAN = UPPER - LOWER
MID = (LOWER + UPPER) / 2

TRACES = collections.Counter()


def counting(fn):
    """``fn`` that counts its traces in TRACES[fn.__name__] (Python runs only while tracing)."""
    @functools.wraps(fn)
    def wrapped(*args, **kwargs):
        TRACES[fn.__name__] += 1
        return fn(*args, **kwargs)
    return wrapped


# Module-level jitted operators with traced eta/prob: one compile per shape.
sbx = jax.jit(operators.sbx_crossover)
pm = jax.jit(operators.polynomial_mutation)
ask = jax.jit(counting(ga.ask))
tell = jax.jit(ga.tell, static_argnames="elite")
init = jax.jit(ga.init, static_argnums=1)
random_feasible = jax.jit(genome.random_feasible, static_argnums=1)


def ks_statistic(samples, cdf):
    """One-sample Kolmogorov-Smirnov statistic sup |F_n - F| of ``samples`` against ``cdf``."""
    x = np.sort(np.asarray(samples, np.float64))
    n = x.size
    f = cdf(x)
    return max((np.arange(1, n + 1) / n - f).max(), (f - np.arange(n) / n).max())


def ks_critical(n, alpha=1e-3):
    """Asymptotic KS critical value: sqrt(-ln(alpha / 2) / 2) / sqrt(n) (1.949 / sqrt(n) at 1e-3)."""
    return np.sqrt(-0.5 * np.log(alpha / 2) / n)


def sbx_beta_cdf(eta):
    """CDF of the unbounded SBX spread factor: 0.5 u^(eta+1) for u <= 1, 1 - 0.5 u^-(eta+1) above."""
    def cdf(u):
        u = np.maximum(u, 1e-300)
        return np.where(u <= 1, 0.5 * u ** (eta + 1), 1 - 0.5 * u ** -(eta + 1))
    return cdf


def pm_delta_cdf(eta):
    """CDF of the unbounded PM step dq in [-1, 1]: 0.5 (1+t)^(eta+1) below 0, 1 - 0.5 (1-t)^(eta+1) above."""
    def cdf(t):
        return np.where(t <= 0, 0.5 * (1 + t) ** (eta + 1), 1 - 0.5 * (1 - t) ** (eta + 1))
    return cdf


def sphere_target():
    """A feasible optimum away from the box centre; see test_ga_minimises_constrained_sphere."""
    # A_FL = 40 -> O_FL in [-20, 0]; O_FL = -12 -> K_FL in [52, 82]; A_HL = 20 -> O_HL in
    # [-10, 30]; O_HL = 8 -> K_HL in [-3, 42].
    return np.float32([40, 20, 55, 15, -12, 8, 7.5])


def sphere(x):
    """Squared distance to sphere_target() in normalised coordinates (x - LOWER) / (UPPER - LOWER)."""
    u = (x - LOWER) / SPAN
    return jnp.sum((u - (sphere_target() - LOWER) / SPAN) ** 2, axis=-1)


# ---------------------------------------------------------------------------------------------
# effective fitness and tournament


def test_effective_fitness():
    f = jnp.float32([1.0, jnp.nan, 3.0, jnp.nan, jnp.inf])
    fallen = jnp.array([False, False, True, True, False])
    np.testing.assert_array_equal(algorithm.effective_fitness(f), [1, np.inf, 3, np.inf, np.inf])
    np.testing.assert_array_equal(
        algorithm.effective_fitness(f, fallen), [1, np.inf, 3 + algorithm.FALL_PENALTY, np.inf, np.inf])
    # A fallen gait with the best possible score loses to an upright one with a large score.
    assert algorithm.effective_fitness(jnp.float32(0.0), True) > algorithm.effective_fitness(jnp.float32(999.0))
    # Among fallen gaits the scalar still ranks them.
    assert algorithm.effective_fitness(jnp.float32(2.0), True) < algorithm.effective_fitness(jnp.float32(3.0), True)


many_tournaments = jax.jit(
    jax.vmap(operators.tournament_select, in_axes=(0, None, None, None)), static_argnums=(2, 3))


def test_tournament_worst_never_best_twice():
    fitness = jax.random.permutation(jax.random.key(1), jnp.arange(P, dtype=jnp.float32))
    idx = np.asarray(many_tournaments(jax.random.split(jax.random.key(0), 200), fitness, P, 2))
    assert idx.shape == (200, P) and idx.dtype == np.int32
    best, worst = int(jnp.argmin(fitness)), int(jnp.argmax(fitness))
    # n = P, size 2: every individual enters exactly two tournaments (NSGA-II scheme).
    assert np.all((idx == best).sum(axis=1) == 2)
    assert not np.any(idx == worst)
    # Size 3: each tournament has 3 distinct contestants, so the two worst never win.
    idx3 = np.asarray(many_tournaments(jax.random.split(jax.random.key(2), 200), fitness, P, 3))
    assert not np.any(np.isin(idx3, np.argsort(np.asarray(fitness))[-2:]))


def test_tournament_frequencies():
    # A binary tournament is a uniform random pair of distinct individuals, so the individual of
    # rank r (0 = best) wins with probability (P - 1 - r) / C(P, 2) per tournament.
    fitness = jax.random.normal(jax.random.key(3), (P,))
    idx = np.asarray(many_tournaments(jax.random.split(jax.random.key(4), 2000), fitness, P, 2))
    rank = np.argsort(np.argsort(np.asarray(fitness)))
    counts = np.bincount(rank[idx.ravel()], minlength=P)
    expected = idx.size * (P - 1 - np.arange(P)) / (P * (P - 1) / 2)
    # Within 5 binomial standard deviations per rank (ranks with expectation 0 are exactly 0).
    sd = np.sqrt(expected * (1 - expected / idx.size))
    assert np.all(np.abs(counts - expected) <= 5 * sd + 1e-9)


def test_tournament_nan_and_fallen_lose_every_meeting():
    # P = 2: every tournament is {0, 1}, so the comparison is checked in each of 100 draws.
    keys = jax.random.split(jax.random.key(5), 100)
    for fitness, want in [([np.nan, 1.0], 1), ([1.0, np.nan], 0), ([np.inf, 1e30], 1)]:
        assert np.all(np.asarray(many_tournaments(keys, jnp.float32(fitness), 1, 2)) == want)
    upright_vs_fallen = algorithm.effective_fitness(jnp.float32([0.0, 900.0]), jnp.array([True, False]))
    assert np.all(np.asarray(many_tournaments(keys, upright_vs_fallen, 1, 2)) == 1)
    # Ties (two NaNs) go to a random contestant.
    tie = np.asarray(many_tournaments(keys, jnp.float32([np.nan, np.nan]), 1, 2))
    assert 20 < tie.sum() < 80


def test_tournament_nan_and_fallen_win_only_among_themselves():
    # P = 30 with 3 NaN (resp. 10 fallen) individuals: they win only when both contestants are
    # NaN (fallen), probability C(3, 2) / C(30, 2) = 3/435 (resp. C(10, 2) / C(30, 2) = 45/435).
    keys = jax.random.split(jax.random.key(6), 300)
    raw = jnp.arange(P, dtype=jnp.float32)
    for bad, fitness in [
        (np.arange(3), raw.at[:3].set(jnp.nan)),
        (np.arange(10), algorithm.effective_fitness(raw, jnp.arange(P) < 10)),
    ]:
        idx = np.asarray(many_tournaments(keys, fitness, P, 2))
        p = len(bad) * (len(bad) - 1) / (P * (P - 1))
        wins = np.isin(idx, bad).sum()
        assert abs(wins - p * idx.size) <= 5 * np.sqrt(p * idx.size)
        # The best upright, finite individual enters two tournaments per draw and wins both.
        assert np.all((idx == len(bad)).sum(axis=1) == 2)


# ---------------------------------------------------------------------------------------------
# SBX


def parents_far_from_bounds(n, half_gap):
    """Parent pairs (n, 7) at MID -+ half_gap * SPAN, far from the bounds."""
    a = np.tile(MID - half_gap * SPAN, (n, 1)).astype(np.float32)
    b = np.tile(MID + half_gap * SPAN, (n, 1)).astype(np.float32)
    return a, b


def test_sbx_prob_zero_copies_and_equal_parents_copy():
    a, b = (random_feasible(k, P) for k in jax.random.split(jax.random.key(0)))
    ca, cb = sbx(jax.random.key(1), a, b, LOWER, UPPER, 20.0, 0.0)
    np.testing.assert_array_equal(ca, a)
    np.testing.assert_array_equal(cb, b)
    ca, cb = sbx(jax.random.key(1), a, a, LOWER, UPPER, 20.0, 1.0)
    np.testing.assert_array_equal(ca, a)
    np.testing.assert_array_equal(cb, a)


def test_sbx_preserves_mean_away_from_bounds():
    # Parents within 10 % of the span around the middle: both bounded spread factors equal the
    # unbounded one (beta at the bound >= 10, 10^-21 vanishes), so clipping never acts.
    key_a, key_b, key_x = jax.random.split(jax.random.key(2), 3)
    a = MID + 0.05 * SPAN * jax.random.uniform(key_a, (P, D), minval=-1, maxval=1)
    b = MID + 0.05 * SPAN * jax.random.uniform(key_b, (P, D), minval=-1, maxval=1)
    ca, cb = sbx(key_x, a, b, LOWER, UPPER, 20.0, 1.0)
    np.testing.assert_allclose(ca + cb, a + b, rtol=1e-6, atol=2e-5)
    assert np.mean(np.asarray(ca) != np.asarray(a)) > 0.3  # crossover did act


@pytest.mark.parametrize("eta", [2.0, 20.0])
def test_sbx_spread_factor_follows_sbx_distribution(eta):
    # 20000 pairs x 7 genes with parents at MID -+ 1 % of the span; each gene is crossed with
    # probability 0.5, so ~70000 spread factors; alpha = 1e-3 critical value ~ 0.0074.
    a, b = parents_far_from_bounds(20000, 0.01)
    ca, cb = (np.asarray(c, np.float64) for c in sbx(jax.random.key(3), a, b, LOWER, UPPER, eta, 1.0))
    crossed = (ca != a) | (cb != b)
    frac = crossed.mean()
    assert abs(frac - 0.5) < 0.01  # per-gene crossover probability 0.5
    beta = (np.abs(ca - cb) / np.abs(a.astype(np.float64) - b))[crossed]
    assert ks_statistic(beta, sbx_beta_cdf(eta)) < ks_critical(beta.size)
    # The test has power: the other eta's distribution is rejected.
    other = 22.0 - eta
    assert ks_statistic(beta, sbx_beta_cdf(other)) > 5 * ks_critical(beta.size)


def test_sbx_pair_probability():
    # A pair is crossed with probability prob; a crossed pair changes some gene unless all 7
    # genes skip (0.5^7), so P(pair changes) = prob (1 - 2^-7).
    a, b = parents_far_from_bounds(20000, 0.01)
    ca, _ = sbx(jax.random.key(4), a, b, LOWER, UPPER, 20.0, 0.9)
    changed = np.any(np.asarray(ca) != a, axis=1).mean()
    assert abs(changed - 0.9 * (1 - 2.0 ** -7)) < 0.01


_unit = hnp.arrays(np.float32, (P, D), elements=st.floats(0.0, 1.0, width=32))
_snap = hnp.arrays(np.int8, (P, D), elements=st.sampled_from([0, 1, 2]))


@settings(max_examples=60, deadline=None)
@given(_unit, _unit, _snap, st.sampled_from([0.5, 2.0, 20.0, 100.0]), st.integers(0, 2**31 - 1))
def test_sbx_and_pm_children_inside_bounds_and_finite(ta, tb, snap, eta, seed):
    # Parents anywhere in the box, many exactly on a bound (snap 0: lower, 1: upper) and many
    # equal to their partner (tb snapped to ta where snap == 2 in the first 10 rows).
    a = LOWER + ta * SPAN
    a = np.where(snap == 0, LOWER, np.where(snap == 1, UPPER, a)).astype(np.float32)
    b = (LOWER + tb * SPAN).astype(np.float32)
    b[:10] = np.where(snap[:10] == 2, a[:10], b[:10])
    k1, k2 = jax.random.split(jax.random.key(seed))
    for child in sbx(k1, a, b, LOWER, UPPER, eta, 1.0) + (pm(k2, a, LOWER, UPPER, eta, 1.0),):
        child = np.asarray(child)
        assert np.all(np.isfinite(child))
        assert np.all((child >= LOWER) & (child <= UPPER))


@pytest.mark.xla_sensitive
def test_sbx_and_pm_extreme_parents_with_and_without_jit():
    # Under jit, XLA may round (upper - lower) / (upper - lower) to 1 + 1 ulp: PM once took
    # a fractional power of -1e-7 there and gave NaN only when jitted.
    lo = np.tile(LOWER, (P, 1))
    hi = np.tile(UPPER, (P, 1))
    for a, b in [(lo, hi), (lo, lo), (hi, hi), (lo, lo + 1e-6 * SPAN), (hi - 1e-6 * SPAN, hi)]:
        b = b.astype(np.float32)
        for eta in (0.5, 20.0, 1000.0):
            k1, k2 = jax.random.split(jax.random.key(int(eta)))
            children = sbx(k1, a, b, LOWER, UPPER, eta, 1.0) + (pm(k2, a, LOWER, UPPER, eta, 1.0),)
            for child in children:
                child = np.asarray(child)
                assert np.all(np.isfinite(child))
                assert np.all((child >= LOWER) & (child <= UPPER))
    # rounding used <= 5 % of the tolerance with each of the 5 XLA CPU flag sets of
    # tests/test_cpg.py's reference check (2026-12-19)
    for x in (lo, hi):
        np.testing.assert_allclose(operators.polynomial_mutation(k2, x, LOWER, UPPER, 0.5, 1.0),
                                   pm(k2, x, LOWER, UPPER, 0.5, 1.0), rtol=1e-5, atol=1e-5)


# ---------------------------------------------------------------------------------------------
# polynomial mutation


def test_pm_prob_zero_is_identity_prob_one_changes_every_gene():
    x = random_feasible(jax.random.key(6), P)
    np.testing.assert_array_equal(pm(jax.random.key(7), x, LOWER, UPPER, 20.0, 0.0), x)
    # Interior genes (no repaired gene sits on a box edge here) all move at prob 1.
    interior = (x > LOWER) & (x < UPPER)
    y = pm(jax.random.key(7), x, LOWER, UPPER, 20.0, 1.0)
    assert bool(jnp.all((y != x) | ~interior))
    assert float(interior.mean()) > 0.95


def test_pm_gene_probability_and_distribution():
    # Individuals at the box centre: (1 - d)^(eta+1) = 0.5^21 ~ 5e-7, so the step dq follows
    # the unbounded PM distribution.
    eta = 20.0
    x = np.tile(MID, (20000, 1)).astype(np.float32)
    y = np.asarray(pm(jax.random.key(8), x, LOWER, UPPER, eta, 1.0 / 7.0), np.float64)
    changed = y != x
    assert abs(changed.mean() - 1 / 7) < 0.006
    dq = ((y - x) / SPAN.astype(np.float64))[changed]
    assert ks_statistic(dq, pm_delta_cdf(eta)) < ks_critical(dq.size)


# ---------------------------------------------------------------------------------------------
# init / ask / tell


def evaluated_state(seed=0, population=P):
    """A state after the first tell, scored by sphere()."""
    k_init, k_ask = jax.random.split(jax.random.key(seed))
    state = init(k_init, population)
    children = ask(k_ask, state, PARAMS, LOWER, UPPER)
    return tell(state, children, sphere(children))


def test_init_is_feasible_and_unevaluated():
    state = init(jax.random.key(0), P)
    assert state.population.shape == (P, D) and state.population.dtype == jnp.float32
    assert bool(jnp.all(genome.is_feasible(state.population)))
    assert bool(jnp.all(state.fitness == jnp.inf)) and state.fitness.shape == (P,)
    assert state.generation.dtype == jnp.int32 and int(state.generation) == 0


def test_first_round_evaluates_the_initial_population():
    state = init(jax.random.key(0), P)
    children = ask(jax.random.key(1), state, PARAMS, LOWER, UPPER)
    np.testing.assert_array_equal(children, state.population)
    fitness = sphere(children)
    told = tell(state, children, fitness)
    # Old fitness is +inf, so no elite replaces an evaluated child.
    np.testing.assert_array_equal(told.population, children)
    np.testing.assert_array_equal(told.fitness, fitness)
    assert int(told.generation) == 1


def test_ask_breeds_feasible_children():
    state = evaluated_state()
    children = ask(jax.random.key(2), state, PARAMS, LOWER, UPPER)
    assert children.shape == (P, D)
    assert bool(jnp.all(genome.is_feasible(children)))
    assert bool(jnp.all(jnp.isfinite(children)))
    assert not np.array_equal(children, state.population)


@pytest.mark.slow
def test_ask_odd_population():
    state = evaluated_state(population=7)
    children = ask(jax.random.key(3), state, PARAMS, LOWER, UPPER)
    assert children.shape == (7, D)
    assert bool(jnp.all(genome.is_feasible(children)))


def test_tell_elitism_rule():
    # Old population: fitness 0..29 (best 0, 1, 2). Children: fitness 10..39 (worst 37, 38, 39).
    # The elite slots of the three worst children go to the best 3 of {37, 38, 39, 0, 1, 2}.
    old = ga.GAState(jnp.zeros((P, D)) + jnp.arange(P)[:, None], jnp.arange(P, dtype=jnp.float32),
                     jnp.int32(4))
    children = 100 + jnp.zeros((P, D)) + jnp.arange(P)[:, None]
    fitness = jnp.arange(P, dtype=jnp.float32) + 10
    new = tell(old, children, fitness)
    assert sorted(np.asarray(new.fitness).tolist()) == [0, 1, 2] + list(range(10, 37))
    np.testing.assert_array_equal(new.population[:, 0], new.fitness + 90 * (new.fitness >= 10))
    assert int(new.generation) == 5
    # Children better than every elite: nothing is replaced.
    new = tell(old, children, fitness - 100)
    np.testing.assert_array_equal(new.fitness, fitness - 100)
    # A NaN child counts as +inf and is the first to go.
    new = tell(old, children, fitness.at[7].set(jnp.nan))
    assert not np.any(np.isnan(new.fitness)) and 17 not in np.asarray(new.fitness)
    assert new.population[7, 0] == 0  # old best took the NaN child's slot


def test_tell_fallen_never_survive_over_upright():
    old = evaluated_state()
    old_best = np.sort(np.asarray(old.fitness))[:3]
    children = random_feasible(jax.random.key(9), P)
    # Every child fell, with raw scores better than any upright gait.
    new = tell(old, children, jnp.zeros(P), fallen=jnp.ones(P, bool))
    np.testing.assert_array_equal(np.sort(np.asarray(new.fitness))[:3], old_best)
    assert np.sum(np.asarray(new.fitness) < algorithm.FALL_PENALTY) == 3
    # Mixed: 20 fallen children with raw 0, 10 upright ones with raw fitness 50 (worse than
    # every old elite): the 3 worst children are fallen, and the upright elites replace them.
    fallen = jnp.arange(P) < 20
    raw = jnp.where(fallen, 0.0, 50.0)
    new = tell(old, children, raw, fallen=fallen)
    fit = np.asarray(new.fitness)
    assert np.sum(fit >= algorithm.FALL_PENALTY) == 17
    np.testing.assert_array_equal(np.sort(fit)[:3], old_best)
    assert np.sum(fit == 50.0) == 10


@pytest.mark.slow
@pytest.mark.xla_sensitive
def test_vmap_ask_tell_matches_loop():
    # Two runs with different seeds and different (traced) hyper-parameters.
    states = [evaluated_state(0), evaluated_state(1)]
    params = [operators.GAParams(),
              operators.GAParams(crossover_prob=0.5, mutation_prob=0.3, eta_c=5.0, eta_m=3.0)]
    keys = jax.random.split(jax.random.key(11), 2)

    def stack(xs):
        return jax.tree.map(lambda *v: jnp.stack([jnp.asarray(u) for u in v]), *xs)

    @jax.jit
    @jax.vmap
    def batched(key, state, params):
        children = ga.ask(key, state, params, LOWER, UPPER)
        return ga.tell(state, children, sphere(children))

    got = batched(keys, stack(states), stack(params))
    for i in range(2):
        children = ask(keys[i], states[i], params[i], LOWER, UPPER)
        want = tell(states[i], children, sphere(children))
        # rounding used <= 9 % of these tolerances with each of the 5 XLA CPU flag sets of
        # tests/test_cpg.py's reference check (2026-12-19)
        np.testing.assert_allclose(got.population[i], want.population, rtol=1e-6, atol=1e-5)
        np.testing.assert_allclose(got.fitness[i], want.fitness, rtol=1e-5, atol=1e-7)
        assert int(got.generation[i]) == int(want.generation) == 2


def test_ask_does_not_retrace_for_new_param_values():
    state = evaluated_state()
    ask(jax.random.key(0), state, operators.GAParams(), LOWER, UPPER)
    before = TRACES["ask"]
    ask(jax.random.key(1), state, operators.GAParams(0.5, 0.2, 3.0, 7.0), LOWER, UPPER)
    ask(jax.random.key(2), evaluated_state(1), operators.GAParams(eta_c=2.0), LOWER, UPPER)
    assert TRACES["ask"] == before


# ---------------------------------------------------------------------------------------------
# a whole run


@functools.partial(jax.jit, static_argnames="num_generations")
@functools.partial(jax.vmap, in_axes=(0, None, None))
def run_sphere(key, params, num_generations):
    """init + (num_generations + 1) ask/tell rounds in one lax.scan; returns state and best-so-far."""
    k_init, key = jax.random.split(key)

    def step(state, k):
        children = ga.ask(k, state, params, LOWER, UPPER)
        state = ga.tell(state, children, sphere(children))
        return state, jnp.min(state.fitness)

    return jax.lax.scan(step, ga.init(k_init, P), jax.random.split(key, num_generations + 1))


@pytest.mark.slow
def test_ga_minimises_constrained_sphere():
    # Population 30, 50 bred generations after the evaluated initial one (1530 evaluations),
    # paper defaults. The optimum is feasible and off-centre; the best of 30 random genomes
    # scores ~0.13 (squared normalised distance). Measured over 64 seeds: median 5e-5, worst
    # 2e-4. Required here for each of 4 seeds: < 1e-3 (~3 % of the span per gene on average).
    states, best = run_sphere(jax.random.split(jax.random.key(0), 4), PARAMS, 50)
    best = np.asarray(best)
    assert best.shape == (4, 51)
    assert np.all(best[:, -1] < 1e-3)
    assert np.all(best[:, 0] > 10 * best[:, -1])
    # Elitism: the best fitness never gets worse from one generation to the next.
    assert np.all(np.diff(best, axis=1) <= 0)
    assert np.all(np.asarray(states.generation) == 51)
    assert bool(jnp.all(genome.is_feasible(states.population)))
    winner = states.population[jnp.arange(4), jnp.argmin(states.fitness, axis=1)]
    # Every gene of each run's best within 2 % of its span of the optimum (64 seeds: <= 0.9 %).
    assert np.all(np.abs(np.asarray(winner) - sphere_target()) <= 0.02 * SPAN)
