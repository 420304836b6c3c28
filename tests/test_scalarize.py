"""Golden tests of mjx_gait.opt.scalarize against the paper's Table 1 (and its errata)."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait.opt import scalarize
from mjx_gait.opt.scalarize import PAPER_NAMES, PAPER_REFERENCE, PAPER_WEIGHTS

TABLE = {row.name: row for row in scalarize.paper_table()}
CONSISTENT = [n for n, r in TABLE.items() if r.note.startswith("consistent")]
INCONSISTENT = [n for n, r in TABLE.items() if r.note.startswith("inconsistent")]


def fx(name, weights=None):
    """Eq. 2 on the row's objectives, in float32 as the GA computes it."""
    row = TABLE[name]
    w = row.weights if weights is None else weights
    return float(scalarize.tchebycheff(jnp.float32(row.objectives), jnp.float32(w)))


def test_table_shape_and_names():
    assert list(TABLE) == list(PAPER_NAMES) == [f"T{i}" for i in range(1, 20)]
    assert len(CONSISTENT) == 15
    assert INCONSISTENT == ["T5", "T6", "T17", "T18"]
    assert scalarize.OBJECTIVES == ("vibration", "velocity", "wsm")
    np.testing.assert_array_equal(PAPER_REFERENCE, [0, -150, -65])


def test_paper_weights_match_csv_and_simplex():
    assert PAPER_WEIGHTS.shape == (19, 3) and PAPER_WEIGHTS.dtype == np.float32
    assert np.all(PAPER_WEIGHTS >= 0)
    np.testing.assert_allclose(PAPER_WEIGHTS.sum(axis=1), 1, atol=1e-6)
    csv_weights = np.stack([TABLE[n].weights for n in PAPER_NAMES])
    np.testing.assert_allclose(PAPER_WEIGHTS, csv_weights, rtol=0, atol=1e-7)
    np.testing.assert_allclose(PAPER_WEIGHTS[15], [1 / 3] * 3, atol=1e-7)
    np.testing.assert_array_equal(PAPER_WEIGHTS[16:], [[.5, .25, .25], [.25, .5, .25], [.25, .25, .5]])


@pytest.mark.parametrize("name", [n for n in CONSISTENT if n not in ("T1", "T16")])
def test_consistent_rows_reproduce_fx(name):
    # E.g. T4, W = (0.2, 0.8, 0): m = (0.1058, -125.1315, -6.1785),
    # max(0.2 * 0.1058, 0.8 * |-150 + 125.1315|, 0) = 0.8 * 24.8685 = 19.8948.
    # Every such row is within 1e-4 of the paper (T15: 0.8 * (65 - 63.7955) = 0.9636 against
    # the printed 0.9635, a last-digit rounding like T1's).
    assert abs(fx(name) - TABLE[name].fx) < 1e-3
    assert abs(fx(name) - TABLE[name].fx) <= 1.01e-4


def test_t1_rounding_of_vibration():
    # T1, W = (1, 0, 0): f(x) = 1 * |0 - 0.0135| = 0.0135, the paper prints 0.0136. The two
    # printed numbers differ by exactly one unit of the 4th decimal (1e-4); one value rounds to
    # both only if it sits at 0.01355 and the two columns were rounded in opposite directions.
    # So the row reproduces to 1e-4 (within the 1e-3 of the other rows) but not to 0.99e-4.
    got = fx("T1")
    assert abs(got - 0.0135) < 1e-7
    assert abs(got - TABLE["T1"].fx) < 1e-3
    assert 0.99e-4 < abs(got - TABLE["T1"].fx) <= 1.01e-4


def test_t16_needs_rounded_weights():
    # T16, W = 1/3 each: m = (0.1013, -103.5880, -11.3905); the largest distance is the WSM
    # one, |-65 + 11.3905| = 53.6095. The paper's 17.8680 is 0.3333 * 53.6095 = 17.86805; the
    # exact 1/3 gives 53.6095 / 3 = 17.86983, 1.8e-3 off, outside the 1e-3 of the other rows.
    assert abs(fx("T16", [0.3333] * 3) - TABLE["T16"].fx) < 1e-4
    exact = fx("T16")
    assert abs(exact - 53.6095 / 3) < 1e-4
    assert 1.7e-3 < abs(exact - TABLE["T16"].fx) < 1.9e-3


@pytest.mark.parametrize("name", INCONSISTENT)
def test_inconsistent_rows_document_the_errata(name):
    # T5 (0.4, 0.6, 0):  0.6 * (150 - 127.7335) = 13.3599; the paper prints 7.3599.
    # T6 (0.6, 0.4, 0):  0.4 * (150 - 134.9670) = 6.0132; the paper prints 4.0242.
    # T17 (1/2, 1/4, 1/4): 1/4 * (150 - 95.7004) = 13.5749; the paper's 27.1498 is twice that
    #   (the velocity weighted by 1/2).
    # T18 (1/4, 1/2, 1/4): 1/2 * (150 - 121.8231) = 14.0885; the paper repeats T17's 27.1498.
    row = TABLE[name]
    formula = float(re.search(r"formula gives ([-0-9.]+)", row.note).group(1))
    assert abs(fx(name) - row.fx) > 0.1
    assert abs(fx(name) - formula) < 1e-3


def test_tchebycheff_broadcasts_and_jits():
    objectives = jnp.float32([TABLE[n].objectives for n in PAPER_NAMES])  # (19, 3)
    all_pairs = jax.jit(scalarize.tchebycheff)(objectives[:, None, :], PAPER_WEIGHTS[None])
    assert all_pairs.shape == (19, 19)
    diag = np.diag(np.asarray(all_pairs))
    np.testing.assert_allclose(diag, [fx(n) for n in PAPER_NAMES], rtol=1e-6)
    # The reference point itself scores 0 under every weight vector.
    at_ref = scalarize.tchebycheff(jnp.float32([0, 150, 65]), PAPER_WEIGHTS)
    np.testing.assert_array_equal(at_ref, np.zeros(19))
