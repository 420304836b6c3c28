"""Tests of mjx_gait.opt.hypervolume: hand-computed volumes, inclusion-exclusion, filtering."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mjx_gait.opt import hypervolume as hv

REF = np.array([2.0, 0.0, 0.0])  # a reference of our own (not HV_REFERENCE)


def inclusion_exclusion(points, ref):
    """Exact volume of the union of the boxes [p, ref] by inclusion-exclusion (small N)."""
    points = [p for p in np.asarray(points, float) if np.all(p < ref)]
    total = 0.0
    for k in range(1, len(points) + 1):
        for sub in itertools.combinations(points, k):
            corner = np.max(sub, axis=0)
            total += (-1) ** (k + 1) * np.prod(ref - corner)
    return total


def test_single_point_box():
    # (2 - 1) g x (0 - -100) mm/s x (0 - -50) mm = 5000
    assert hv.hypervolume([[1.0, -100.0, -50.0]], REF) == pytest.approx(5000.0)


def test_two_overlapping_boxes():
    # box 1: 1 x 100 x 50 = 5000; box 2 (0.5, -50, -60): 1.5 x 50 x 60 = 4500;
    # overlap from (1, -50, -50): 1 x 50 x 50 = 2500; union 5000 + 4500 - 2500 = 7000
    pts = [[1.0, -100.0, -50.0], [0.5, -50.0, -60.0]]
    assert hv.hypervolume(pts, REF) == pytest.approx(7000.0)


def test_dominated_outside_and_invalid_points_add_nothing():
    pts = [[1.0, -100.0, -50.0], [0.5, -50.0, -60.0]]
    extra = [
        [1.5, -50.0, -20.0],  # dominated by the first point
        [1.0, -100.0, -50.0],  # a duplicate
        [2.5, -200.0, -70.0],  # worse than the reference in vibration
        [0.1, 10.0, -70.0],  # walks backward: m_v > 0
        [0.1, -120.0, 0.0],  # on the reference in wsm: zero volume
        [np.nan, -140.0, -60.0],  # broken rollout
    ]
    assert hv.hypervolume(pts + extra, REF) == pytest.approx(7000.0)
    assert hv.hypervolume(np.zeros((0, 3)), REF) == 0.0
    assert hv.hypervolume(extra[2:], REF) == 0.0


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 6), st.just(3)),
                  elements=st.floats(-1.0, 1.2)))
def test_matches_inclusion_exclusion(pts):
    ref = np.array([1.0, 1.0, 1.0])
    assert hv.hypervolume(pts, ref) == pytest.approx(inclusion_exclusion(pts, ref), abs=1e-9)


def test_nondominated_mask():
    pts = np.array([[1, 4, 0], [2, 3, 0], [2, 4, 0], [1, 4, 0], [np.nan, 0, 0], [0, 5, 1]], float)
    # [2,4,0] dominated by [1,4,0]; the duplicate of row 0 is dropped; NaN never kept
    np.testing.assert_array_equal(hv.nondominated(pts), [True, True, False, False, False, True])
    assert hv.hypervolume(pts[hv.nondominated(pts)], [3, 6, 2]) == pytest.approx(
        hv.hypervolume(pts, [3, 6, 2]))


def test_gait_hypervolume_flips_signs_and_drops_fallen():
    # reported (vibration, velocity, wsm) = (1, 100, 50) -> m = (1, -100, -50): 5000
    obj = np.array([[1.0, 100.0, 50.0], [0.1, 140.0, 60.0]])
    assert hv.gait_hypervolume(obj, [False, True], REF) == pytest.approx(5000.0)
    # against the default reference (2 g, 0 mm/s, -100 mm of WSM): 1 x 100 x 150
    assert hv.gait_hypervolume(obj, [False, True]) == pytest.approx(15000.0)
    # a gait with a negative margin still counts: (1, 100, -40) -> 1 x 100 x 60
    assert hv.gait_hypervolume([[1.0, 100.0, -40.0]]) == pytest.approx(6000.0)
    assert hv.HV_BOX == pytest.approx(2 * 150 * 165)
