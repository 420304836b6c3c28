"""The host driver (opt/search.py) runs the registry's optimisers on a box problem."""

import jax
import numpy as np
import pytest

from mjx_gait.opt import ga, nsga2, search
from mjx_gait.opt.algorithm import Problem


def _problem(weights):
    box = search.Box(np.zeros(3), np.ones(3), ("a", "b", "c"))
    return Problem(1, np.asarray(weights, np.float32), np.array([1.0, 1.0], np.float32), box)


def _zdt1ish(x):
    """Two minimised objectives; the front is x1 = x2 = 0, f2 = 1 - sqrt(f1)."""
    g = 1 + 4 * x[:, 1:].mean(1)
    f1 = x[:, 0]
    return np.stack([f1, g * (1 - np.sqrt(f1 / g))], 1), x[:, 2] > 0.95


def test_box_repair_and_draws_stay_inside():
    box = search.Box([0, -1], [1, 1])
    x = np.asarray(box.random_feasible(jax.random.key(0), 100))
    assert x.shape == (100, 2) and np.all(x >= box.lower) and np.all(x <= box.upper)
    np.testing.assert_array_equal(np.asarray(box.repair(np.array([[2.0, -3.0]]))), [[1, -1]])
    with pytest.raises(ValueError, match="box"):
        search.Box([0, 1], [1, 1])


def _gap(o):
    return np.mean(o[:, 1] - (1 - np.sqrt(o[:, 0])))


def test_nsga2_approaches_the_front_and_avoids_fallen():
    p = _problem([[0.5, 0.5]])
    algo = nsga2.make(p, ga.GAOptions(population=24, generations=15))
    gens = search.minimize(algo, p, _zdt1ish, 15, jax.random.key(1), log=None)
    first, last = gens[0], gens[-1]
    assert _gap(last.objectives[~last.fallen]) < 0.5 * _gap(first.objectives[~first.fallen])
    assert last.fallen.mean() < first.fallen.mean() + 0.05
    front = search.pareto_mask(last.objectives, last.fallen)
    assert front.any() and not np.any(front & last.fallen)


def test_tchebycheff_ga_per_weight_improves():
    p = _problem([[0.9, 0.1], [0.1, 0.9]])
    algo = ga.make(p, ga.GAOptions(population=12, generations=12))
    gens = search.minimize(algo, p, _zdt1ish, 12, jax.random.key(2), log=None)
    fx = [search.scalarised(g.objectives, p.signs, p.weights, np.zeros(2), np.ones(2))
          .reshape(2, 2, 12)[[0, 1], [0, 1]].min(1) for g in gens]
    assert np.all(fx[-1] < fx[0])


def test_pareto_mask():
    m = np.array([[0, 1], [1, 0], [1, 1], [0.5, 0.5], [0, 0]])
    np.testing.assert_array_equal(search.pareto_mask(m[:4]), [True, True, False, True])
    np.testing.assert_array_equal(search.pareto_mask(m, [0, 0, 0, 0, 1]),
                                  [True, True, False, True, False])
