"""Tests of mjx_gait.sim.genome: boxes, clip, repair and feasibility (paper eqs. 3-5)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mjx_gait.sim import genome
from mjx_gait.sim.genome import GENES, LOWER, UPPER

# One batch shape for every property, so each jitted function compiles once.
BATCH = 16

# Any finite float32, with the box edges and the eq. 4 break points drawn often.
_EDGES = sorted({float(v) for v in np.concatenate([LOWER, UPPER])} | {0.0, 30.0, -10.0, 10.0})
finite = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False, width=32),
    st.floats(-200.0, 200.0, width=32),
    st.sampled_from(_EDGES),
)
batches = hnp.arrays(np.float32, (BATCH, genome.NUM_GENES), elements=finite)
unit = hnp.arrays(np.float32, (BATCH, genome.NUM_GENES), elements=st.floats(0.0, 1.0, width=32))

clip_repair = jax.jit(lambda x: genome.repair(genome.clip(x)))
repair = jax.jit(genome.repair)
feasible = jax.jit(genome.is_feasible, static_argnames="atol")


def feasible_from_unit(t):
    """Maps t in [0, 1]^(B, 7) onto feasible genomes: A and w_sw by t, O and K by t in their intervals."""
    x = LOWER + t * (UPPER - LOWER)
    x[:, genome.O_FL] = -40 + x[:, genome.A_FL] / 2 + t[:, genome.O_FL] * (60 - x[:, genome.A_FL])
    x[:, genome.O_HL] = -20 + x[:, genome.A_HL] / 2 + t[:, genome.O_HL] * (60 - x[:, genome.A_HL])
    x[:, genome.K_FL] = -x[:, genome.O_FL] + x[:, genome.A_FL] / 2 + 20 + 30 * t[:, genome.K_FL]
    x[:, genome.K_HL] = -x[:, genome.O_HL] + x[:, genome.A_HL] / 2 - 5 + 45 * t[:, genome.K_HL]
    return x.astype(np.float32)


def test_constants():
    assert GENES == ("A_FL", "A_HL", "K_FL", "K_HL", "O_FL", "O_HL", "w_sw")
    assert genome.NUM_GENES == 7
    assert LOWER.dtype == UPPER.dtype == np.float32
    np.testing.assert_array_equal(LOWER, np.float32([0.01, 0.01, 0, -45, -40, -20, 1]))
    np.testing.assert_array_equal(UPPER, [60, 60, 90, 60, 20, 40, 12])


def test_knee_boxes_are_the_hull_of_eq4():
    # Extremes of the eq. 4 K intervals over a dense grid of feasible (A, O):
    # K_FL in [A_FL, 90] and K_HL in [A_HL - 45, 60] (module docstring); the grid reaches
    # both upper edges exactly and comes within 0.01 of the lower ones.
    a = np.linspace(0.01, 60, 601)
    s = np.linspace(0, 1, 101)[:, None]
    o_fl = -40 + a / 2 + s * (60 - a)
    o_hl = -20 + a / 2 + s * (60 - a)
    k_fl_lo, k_fl_hi = -o_fl + a / 2 + 20, -o_fl + a / 2 + 50
    k_hl_lo, k_hl_hi = -o_hl + a / 2 - 5, -o_hl + a / 2 + 40
    assert k_fl_lo.min() >= LOWER[genome.K_FL] and k_fl_hi.max() <= UPPER[genome.K_FL] + 1e-9
    assert k_hl_lo.min() >= LOWER[genome.K_HL] and k_hl_hi.max() <= UPPER[genome.K_HL] + 1e-9
    np.testing.assert_allclose([k_fl_lo.min(), k_fl_hi.max()], [0.01, 90], atol=1e-9)
    np.testing.assert_allclose([k_hl_lo.min(), k_hl_hi.max()], [-44.99, 60], atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(batches)
def test_repair_of_clip_is_feasible_and_inside_the_boxes(x):
    r = np.asarray(clip_repair(x))
    assert np.all(np.isfinite(r))
    assert np.all(feasible(r, atol=0.0))
    # The K boxes hold every repaired value, with no slack even in float32.
    assert np.all((r >= LOWER) & (r <= UPPER))


@settings(max_examples=100, deadline=None)
@given(batches)
def test_repair_is_idempotent(x):
    r = clip_repair(x)
    np.testing.assert_array_equal(repair(r), r)


@pytest.mark.xla_sensitive
@settings(max_examples=100, deadline=None)
@given(unit)
def test_feasible_point_is_unchanged(t):
    x = feasible_from_unit(t)
    assert np.all(feasible(x))
    # The float32 rounding of the construction can leave a point 1 ulp outside an interval
    # (1.9e-6 measured with XLA_FLAGS=--xla_cpu_max_isa=SSE4_2, 0 with 4 other flag sets).
    np.testing.assert_allclose(repair(x), x, rtol=0, atol=1e-5)
    np.testing.assert_allclose(clip_repair(x), x, rtol=0, atol=1e-5)


def test_repair_moves_o_then_k():
    # A_FL = 40: O_FL in [-20, 0]; O_FL = 10 -> 0; then K_FL in [-0 + 20 + 20, 0 + 20 + 50] =
    # [40, 70]; K_FL = 5 -> 40. A_HL = 20: O_HL in [-10, 30]; O_HL = -15 -> -10; K_HL in
    # [10 + 10 - 5, 10 + 10 + 40] = [15, 60]; K_HL = 70 -> 60.
    x = np.float32([40, 20, 5, 70, 10, -15, 3])
    np.testing.assert_allclose(genome.repair(x), [40, 20, 40, 60, 0, -10, 3])
    assert not genome.is_feasible(x)
    assert genome.is_feasible(genome.repair(x))


def test_clip_and_shapes():
    x = np.float32([[-1, 99, -50, 70, -41, 41, 13], [1, 2, 3, 4, 5, 6, 7]])
    np.testing.assert_array_equal(genome.clip(x)[0], np.float32([0.01, 60, 0, 60, -40, 40, 12]))
    np.testing.assert_array_equal(genome.clip(x)[1], x[1])
    batch = np.zeros((2, 3, 7), np.float32)
    assert genome.repair(batch).shape == (2, 3, 7)
    assert genome.is_feasible(batch).shape == (2, 3)


def test_random_feasible():
    x = jax.jit(genome.random_feasible, static_argnums=1)(jax.random.key(0), 500)
    assert x.shape == (500, 7) and x.dtype == jnp.float32
    assert bool(jnp.all(genome.is_feasible(x)))
    # Uniform in the box before repair: A and w_sw are untouched by the repair.
    for i in (genome.A_FL, genome.A_HL, genome.W_SW):
        assert abs(float(x[:, i].mean()) - (LOWER[i] + UPPER[i]) / 2) < 0.06 * (UPPER[i] - LOWER[i])


def test_parse_genome_valid():
    x = genome.parse_genome(" 30, 30, 60, 20, -10, 10, 6 ")
    assert x.shape == (7,) and x.dtype == np.float32
    np.testing.assert_array_equal(x, [30, 30, 60, 20, -10, 10, 6])
    # On a constraint edge: A_FL = 60 forces O_FL = -10 exactly.
    genome.parse_genome("60,0.01,90,60,-10,-19.995,12")


@pytest.mark.parametrize(
    "text, match",
    [
        ("1,2,3", "got 3 fields"),
        ("1,2,3,4,5,6,7,8", "got 8 fields"),
        ("30,30,60,20,-10,ten,6", "O_HL is not a number: 'ten'"),
        ("30,30,60,20,-10,10,", "w_sw is not a number"),
        ("30,nan,60,20,-10,10,6", "A_HL is not finite"),
        ("30,30,60,20,-10,10,inf", "w_sw is not finite"),
        ("30,30,60,20,-10,10,13", r"w_sw = 13 is outside its box \[1, 12\] rad/s"),
        ("0,30,60,20,-10,10,6", r"A_FL = 0 is outside its box \[0.01, 60\] deg"),
        ("30,30,60,20,10,10,6", r"O_FL = 10 violates eq. 4: .* = \[-25, 5\] deg"),
        ("30,30,60,20,-10,30,6", r"O_HL = 30 violates eq. 4: .* = \[-5, 25\] deg"),
        ("30,30,80,20,-10,10,6", r"K_FL = 80 violates eq. 4: .*\+ 50\] = \[45, 75\] deg"),
        ("30,30,60,-1,-10,10,6", r"K_HL = -1 violates eq. 4: .* = \[0, 45\] deg"),
    ],
)
def test_parse_genome_errors(text, match):
    with pytest.raises(ValueError, match=match) as err:
        genome.parse_genome(text)
    assert "\n" not in str(err.value)


def test_check_feasible_reports_first_violation():
    # Both O_FL and K_HL are off; the O_FL message comes first (eq. 4 order O, then K).
    with pytest.raises(ValueError, match="^O_FL"):
        genome.check_feasible(np.float32([30, 30, 60, -30, 10, 10, 6]))
    genome.check_feasible(genome.repair(np.float32([30, 30, 60, -30, 10, 10, 6])))
