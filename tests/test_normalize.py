"""Tests of mjx_gait.opt.normalize: the normalised Tchebycheff and the ideal/nadir estimate."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait.opt import normalize, scalarize


def test_defaults_are_documented_points():
    np.testing.assert_array_equal(normalize.DEFAULT_IDEAL, scalarize.PAPER_REFERENCE)
    np.testing.assert_array_equal(normalize.DEFAULT_NADIR, [1.5, 0.0, 100.0])


def test_golden_value():
    # f = (0.6 g, 90 mm/s, 26 mm) -> m = (0.6, -90, -26); scaled by the defaults:
    # (0.6 - 0) / 1.5 = 0.4, (-90 + 150) / 150 = 0.4, (-26 + 65) / 65 = 0.6.
    # Weights (0.5, 0.25, 0.25): max(0.2, 0.1, 0.15) = 0.2.
    g = normalize.normalized_tchebycheff(jnp.array([0.6, 90.0, 26.0]), jnp.array([0.5, 0.25, 0.25]))
    assert float(g) == pytest.approx(0.2, rel=1e-6)


def test_ideal_is_zero_nadir_is_max_weight_and_batches():
    w = jnp.asarray(scalarize.PAPER_WEIGHTS)  # (19, 3)
    ideal_f = normalize.DEFAULT_IDEAL * np.float32([1, -1, -1])  # reported form
    nadir_f = normalize.DEFAULT_NADIR * np.float32([1, -1, -1])
    f = jnp.stack([ideal_f, nadir_f])[:, None, :]  # (2, 1, 3) against (19, 3)
    g = np.asarray(normalize.normalized_tchebycheff(f, w))
    assert g.shape == (2, 19)
    np.testing.assert_allclose(g[0], 0.0, atol=1e-7)
    np.testing.assert_allclose(g[1], np.max(scalarize.PAPER_WEIGHTS, axis=1), rtol=1e-6)


def test_monotone_beyond_the_ideal():
    # 160 mm/s is better than the ideal 150: eq. 2 (|F - m|) penalises it, this does not.
    w = jnp.array([0.0, 1.0, 0.0])
    fast, faster = jnp.array([0.5, 150.0, 30.0]), jnp.array([0.5, 160.0, 30.0])
    assert normalize.normalized_tchebycheff(faster, w) < normalize.normalized_tchebycheff(fast, w)
    assert scalarize.tchebycheff(faster, w) > scalarize.tchebycheff(fast, w)


def test_estimate_ideal_nadir_ignores_fallen_and_nan():
    obj = np.float32([[0.5, 80, 30], [0.9, 20, 50], [0.01, 300, 90], [np.nan, 10, 10]])
    fallen = np.array([False, False, True, False])
    ideal, nadir = jax.jit(normalize.estimate_ideal_nadir)(obj, fallen)
    # upright, finite rows 0 and 1: m = (0.5, -80, -30), (0.9, -20, -50)
    np.testing.assert_allclose(ideal, [0.5, -80, -50])
    np.testing.assert_allclose(nadir, [0.9, -20, -30])


def test_estimate_all_fallen_gives_defaults_and_min_span():
    obj = np.float32([[0.5, 80, 30], [0.6, 70, 20]])
    ideal, nadir = normalize.estimate_ideal_nadir(obj, np.array([True, True]))
    np.testing.assert_array_equal(ideal, normalize.DEFAULT_IDEAL)
    np.testing.assert_array_equal(nadir, normalize.DEFAULT_NADIR)
    # one upright gait: ideal = nadir, widened by MIN_SPAN
    ideal, nadir = normalize.estimate_ideal_nadir(obj[:1])
    np.testing.assert_allclose(nadir - ideal, normalize.MIN_SPAN, rtol=1e-5)
    assert np.isfinite(np.asarray(normalize.normalized_tchebycheff(obj, [1 / 3] * 3, ideal,
                                                                   nadir))).all()
