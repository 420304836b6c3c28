"""Tests of mjx_gait.opt.nsga2: sorting, crowding, survival, falls, ZDT1, the jitted step."""

import pytest
import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mjx_gait.opt import nsga2, operators
from mjx_gait.sim import genome
from mjx_gait.opt.hypervolume import hypervolume

INF = np.inf
rank_fn = jax.jit(nsga2.non_dominated_rank)
crowd_fn = jax.jit(nsga2.crowding_distance)


def reference_rank(m):
    """Deb's fast non-dominated sort, written as plain Python loops."""
    m = np.asarray(m)
    n = len(m)
    dom = lambda a, b: np.all(a <= b) and np.any(a < b)  # noqa: E731
    rank = np.full(n, -1)
    k = 0
    while (rank < 0).any():
        front = [j for j in range(n) if rank[j] < 0
                 and not any(rank[i] < 0 and dom(m[i], m[j]) for i in range(n))]
        rank[front] = k
        k += 1
    return rank


# Hand-made set (third objective constant, so the problem is 2-D):
#   front 0: A(1,4) B(2,3) C(3,2) D(4,1)
#   front 1: E(2,4) (dominated by A, B), F(3,3) (by B, C)
#   front 2: G(4,4) (dominated by E and F, and by all of front 0)
HAND = np.float32([[1, 4, 0], [2, 3, 0], [3, 2, 0], [4, 1, 0], [2, 4, 0], [3, 3, 0], [4, 4, 0]])


def test_rank_hand_made_fronts():
    np.testing.assert_array_equal(rank_fn(HAND), [0, 0, 0, 0, 1, 1, 2])


def test_crowding_hand_made_fronts():
    rank = rank_fn(HAND)
    c = np.asarray(crowd_fn(HAND, rank))
    # Front 0 spans 3 in both objectives. Objective 0 order A B C D: B gets (3 - 1)/3, C (4 - 2)/3;
    # objective 1 order D C B A: C gets (3 - 1)/3, B (4 - 2)/3; the constant third adds 0.
    # So B = C = 4/3; A and D are boundaries (inf). Front 1 has 2 points, front 2 one: all inf.
    np.testing.assert_allclose(c[[1, 2]], [4 / 3, 4 / 3], rtol=1e-6)
    assert np.all(np.isinf(c[[0, 3, 4, 5, 6]]))


def test_crowding_uneven_spacing_and_duplicates():
    # One front of 5 on the line f1 + f0 = 10: f0 = 0, 1, 5, 5, 10 (a duplicate at 5).
    m = np.float32([[0, 10, 7], [1, 9, 7], [5, 5, 7], [5, 5, 7], [10, 0, 7]])
    rank = rank_fn(m)
    np.testing.assert_array_equal(rank, [0, 0, 0, 0, 0])  # duplicates do not dominate each other
    c = np.asarray(crowd_fn(m, rank))
    assert np.isinf(c[0]) and np.isinf(c[4])
    # Objective 0 order (ties by index) 0, 1, 2, 3, 4: point 1 (5 - 0)/10, point 2 (5 - 1)/10,
    # point 3 (10 - 5)/10; objective 1 order 4, 2, 3, 1, 0 (values 0, 5, 5, 9, 10): point 2
    # (5 - 0)/10, point 3 (9 - 5)/10, point 1 (10 - 5)/10. Sums: 1.0, 0.9, 0.9.
    np.testing.assert_allclose(c[1:4], [1.0, 0.9, 0.9], rtol=1e-6)


def test_crowding_all_duplicates_is_zero_not_nan():
    m = np.float32([[1, 2, 3]] * 4)
    c = np.asarray(crowd_fn(m, rank_fn(m)))
    np.testing.assert_array_equal(c, [0, 0, 0, 0])  # no extent in any objective


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.float32, st.tuples(st.integers(1, 24), st.just(3)),
                  elements=st.integers(0, 4).map(float)))
def test_rank_matches_reference_with_ties(m):
    # Small integer grid: many ties and duplicates. Padded to 24 rows so one compile serves.
    n = len(m)
    pad = np.full((24 - n, 3), 1e9, np.float32)  # dominated by every real point: last front
    r = np.asarray(rank_fn(np.concatenate([m, pad])))
    np.testing.assert_array_equal(r[:n], reference_rank(m))
    c = np.asarray(crowd_fn(np.concatenate([m, pad]), r))
    assert not np.isnan(c).any() and (c >= 0).all()


def test_falls_and_nans_rank_behind_upright():
    # The fallen gait has the best raw objectives; the NaN row would be best too.
    m = np.float32([[0.1, -200, -80], [1.0, -50, -10], [1.2, -40, -5], [0.1, -90, np.nan],
                    [0.5, -10, -2]])
    fallen = np.array([True, False, False, False, True])
    rank, _ = jax.jit(nsga2.rank_and_crowding)(m, fallen)
    rank = np.asarray(rank)
    assert rank[1] == 0 and rank[2] == 1  # upright: 1 dominates 2
    # Fallen: 0 dominates 4 among themselves; both behind every upright gait; NaN last.
    assert rank[0] == 2 and rank[4] == 3 and rank[3] == 4


def test_survival_by_rank_then_crowding():
    keep, _, _ = jax.jit(nsga2.survival, static_argnums=2)(HAND, np.zeros(7, bool), 5)
    # All of front 0 (4 points), then one of front 1 (both inf crowding: the lower index).
    np.testing.assert_array_equal(np.sort(keep[:4]), [0, 1, 2, 3])
    assert keep[4] == 4
    # Within front 0 the boundaries (inf) come first.
    assert set(np.asarray(keep[:2])) == {0, 3}


def test_crowded_key_is_exact_on_ties():
    rank = jnp.array([1, 0, 0, 1, 0], jnp.int32)
    crowd = jnp.array([INF, 0.5, INF, INF, 0.5], jnp.float32)
    np.testing.assert_array_equal(nsga2.crowded_key(rank, crowd), [2, 1, 0, 2, 1])


@pytest.mark.slow
def test_tournament_prefers_lower_rank_then_crowding():
    # Two individuals: every tournament pits them against each other; the winner is always 0.
    state = nsga2.NSGA2State(
        population=jnp.zeros((2, 7)), objectives=jnp.zeros((2, 3)), fallen=jnp.zeros(2, bool),
        rank=jnp.array([0, 0], jnp.int32), crowding=jnp.array([2.0, 1.0]),
        generation=jnp.ones((), jnp.int32))
    key = nsga2.crowded_key(state.rank, state.crowding)
    wins = operators.tournament_select(jax.random.key(0), key, 64)
    assert np.all(np.asarray(wins) == 0)


# --- ZDT1 -------------------------------------------------------------------------------------

ZDT_D = 7
ZDT_LOWER = np.zeros(ZDT_D, np.float32)
ZDT_UPPER = np.ones(ZDT_D, np.float32)
ZDT_P = 40
ZDT_GENERATIONS = 60
ZDT_REF = np.array([1.1, 1.1])
ZDT_HV_IDEAL = 1.21 - 1 / 3  # 1.1 x 1.1 box minus the area under f2 = 1 - sqrt(f1), f1 in [0, 1]
ZDT_HV_THRESHOLD = 0.84  # 96 % of the ideal 0.8767; seeds 0-11 gave 0.853-0.859 (40 points)


def zdt1(x):
    """ZDT1 (Zitzler, Deb, Thiele 2000) in 7 variables on [0, 1]; Pareto front g = 1."""
    f1 = x[:, 0]
    g = 1.0 + 9.0 * jnp.mean(x[:, 1:], axis=1)
    return jnp.stack([f1, g * (1.0 - jnp.sqrt(f1 / g))], axis=1)


def identity(x):
    return x


@jax.jit
def run_zdt1(key):
    k_init, key = jax.random.split(key)
    state = nsga2.init(k_init, ZDT_P, ZDT_LOWER, ZDT_UPPER, identity, num_objectives=2)

    def step(state, k):
        children = nsga2.ask(k, state, operators.GAParams(mutation_prob=1.0 / ZDT_D), ZDT_LOWER,
                             ZDT_UPPER, identity)
        return nsga2.tell(state, children, zdt1(children), minimise=False), None

    state, _ = jax.lax.scan(step, state, jax.random.split(key, ZDT_GENERATIONS + 1))
    return state


@pytest.mark.slow
def test_zdt1_reaches_hypervolume():
    for seed in (0, 1):
        state = run_zdt1(jax.random.key(seed))
        assert int(state.generation) == ZDT_GENERATIONS + 1
        hv = hypervolume(np.asarray(state.objectives), ZDT_REF)
        assert hv >= ZDT_HV_THRESHOLD, (seed, hv, ZDT_HV_IDEAL)
        assert np.all(np.asarray(state.rank) == 0)  # the whole population is one front


# --- the generation step ----------------------------------------------------------------------

@pytest.mark.slow
def test_step_with_the_physics():
    # 2 seeds x (2 weight vectors x 4) gaits of 0.3 s through MuJoCo C, 2 generations, through
    # the one generation step (algorithm: nsga2).
    from mjx_gait import config as config_lib
    from mjx_gait.opt import optimizer
    from mjx_gait.evaluate import make_evaluate_fn, make_timing

    cfg = config_lib.apply_overrides({}, ["algorithm=nsga2", "seeds=2", "ga.population=4",
                                          "ga.elite=1", "scalarize.weights=[[0,1,0],[0,0,1]]"])
    fn, params = make_evaluate_fn(make_timing(0.3), "mujoco")
    step = jax.jit(optimizer.make_generation_step(cfg, fn, shard=False))
    carry = optimizer.init_carry(cfg)
    for g in range(2):
        carry, metrics = step(params, carry, optimizer.generation_key(cfg, g))
    obj = np.asarray(metrics["evaluated_objectives"])
    state = carry.state
    assert obj.shape == (2, 8, 3) and np.isfinite(obj).all()
    assert np.all(genome.is_feasible(state.population))
    # the survivors' objectives are the minimised m of evaluated gaits
    m = np.asarray(state.objectives)
    assert np.isfinite(m).all() and np.all(np.asarray(state.generation) == 2)
