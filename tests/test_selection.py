"""Selection that can see a difference (issue 42): the bootstrap intervals over worlds and
domination outside them (loop/stats.py), the world seeds and the elite archive
(loop/selection.py). Pure numpy on synthetic data, no physics."""

import numpy as np
import pytest

from mjx_gait.loop import selection, stats


def test_the_bootstrap_interval_holds_the_mean_and_has_the_normal_width():
    x = np.random.default_rng(3).normal(1000.0, 100.0, 64)  # mm, 64 worlds
    mean, lo, hi = stats.bootstrap_mean(x)
    assert mean == pytest.approx(x.mean()) and lo < mean < hi
    # The normal approximation: 2 x 1.96 sd / sqrt(64) = 49 mm wide for sd 100 mm.
    assert 40.0 < hi - lo < 60.0
    assert (lo, hi) == stats.bootstrap_mean(x)[1:]  # seeded: a pure function
    assert stats.bootstrap_mean(x, seed=1)[1] != lo
    _, lo90, hi90 = stats.bootstrap_mean(x, level=0.9)
    assert lo < lo90 < hi90 < hi
    assert stats.bootstrap_mean(np.full(8, 5.0))[1:] == (5.0, 5.0)  # no spread, no width
    with pytest.raises(ValueError, match="level"):
        stats.bootstrap_mean(x, level=1.0)
    with pytest.raises(ValueError, match="values"):
        stats.bootstrap_mean(np.zeros(0))


def test_rows_of_one_call_share_the_resampled_worlds():
    x = np.random.default_rng(4).normal(0.0, 1.0, 32)
    mean, lo, hi = stats.bootstrap_mean(np.stack([x, x + 10.0, 2 * x]))
    # Paired: the same resampled worlds, so a shift or a scale of the values moves the interval
    # exactly (up to rounding).
    np.testing.assert_allclose([lo[1] - lo[0], hi[1] - hi[0]], [10.0, 10.0], rtol=1e-12)
    np.testing.assert_allclose([lo[2], hi[2]], [2 * lo[0], 2 * hi[0]], rtol=1e-12)
    # ... and a separate call on the same number of worlds draws them alike.
    assert stats.bootstrap_mean(x + 10.0)[1] == pytest.approx(lo[1], rel=1e-12)


def test_intervals_give_the_rows_keys_and_a_fall_free_run_a_point():
    dist = np.linspace(900.0, 1100.0, 16)
    row = stats.intervals(dist, np.zeros(16, bool))
    assert set(row) == {"distance_mm_ci", "fall_rate", "fall_rate_ci"}
    assert row["fall_rate"] == 0.0 and row["fall_rate_ci"] == [0.0, 0.0]
    assert row["distance_mm_ci"][0] < 1000.0 < row["distance_mm_ci"][1]
    fallen = np.arange(16) < 4  # 4 of 16
    row = stats.intervals(dist, fallen)
    assert row["fall_rate"] == 0.25 and row["fall_rate_ci"][0] < 0.25 < row["fall_rate_ci"][1]
    assert stats.intervals(dist, np.ones(16, bool))["fall_rate_ci"] == [1.0, 1.0]


def _row(name, mean_mm, falls, worlds=64, sd_mm=60.0, seed=0):
    rng = np.random.default_rng(seed)
    dist = rng.normal(mean_mm, sd_mm, worlds)
    fallen = np.zeros(worlds, bool)
    fallen[rng.permutation(worlds)[:falls]] = True
    return {"controller": name, "distance_mm": float(dist.mean()), "falls": falls,
            **stats.intervals(dist, fallen)}


def test_domination_needs_both_outside_the_intervals_and_one_strictly():
    fast = _row("gait 0 alone", 1200.0, 5, seed=1)  # the fast gait falls
    safe = _row("gait 1 alone", 700.0, 0, seed=2)  # the safe one does not
    assert stats.fastest_and_safest([fast, safe]) == (fast, safe)
    far = _row("evolved", 1300.0, 0, seed=3)  # farther outside the intervals, no fall
    c = stats.compare(far, fast, safe)
    assert c == {"distance_at_least": True, "distance_above": True, "falls_at_most": True,
                 "falls_below": False, "dominates": True}
    assert stats.dominates(far, fast, safe)
    # Run A's case: 1159 against 1163 mm, within the worlds' spread.
    tie = _row("evolved", 1159.0, 0, seed=3)
    fast_a = _row("amble", 1163.0, 5, seed=1)
    c = stats.compare(tie, fast_a, safe)
    assert not c["distance_at_least"] and c["falls_at_most"] and not c["dominates"]
    # Farther, but it falls where the safe gait does not.
    assert not stats.compare(_row("evolved", 1300.0, 3, seed=3), fast, safe)["falls_at_most"]
    # Neither strictly: two fall-free controllers tie on falls, and an equal distance is not
    # above.
    same = {"distance_mm_ci": [1000.0, 1000.0], "fall_rate_ci": [0.0, 0.0]}
    c = stats.compare(same, same, same)
    assert c["distance_at_least"] and c["falls_at_most"] and not c["dominates"]
    # Strictly on falls only: the same distance (no spread) and no fall against 20 of 64.
    risky = {"distance_mm_ci": [1000.0, 1000.0], "fall_rate_ci": [0.2, 0.43]}
    c = stats.compare(same, risky, risky)
    assert c["falls_below"] and not c["distance_above"] and c["dominates"]


def test_the_paired_test_sees_a_gain_the_worlds_spread_hides():
    rng = np.random.default_rng(4)
    floor = rng.normal(1200.0, 150.0, 64)  # the worlds' own spread: shared by both
    fast = floor + rng.normal(0.0, 10.0, 64)
    better = fast + 30.0 + rng.normal(0.0, 10.0, 64)  # 30 mm farther in every world
    none = np.zeros(64, bool)
    # Side by side, the intervals overlap (30 mm against a ~75 mm spread of each mean) ...
    a = {"distance_mm_ci": list(stats.bootstrap_mean(better)[1:]), "fall_rate_ci": [0.0, 0.0]}
    f = {"distance_mm_ci": list(stats.bootstrap_mean(fast)[1:]), "fall_rate_ci": [0.0, 0.0]}
    assert not stats.compare(a, f, f)["dominates"]
    # ... world by world the gain is clear, and no fall against a fall-free gait ties.
    p = stats.compare_paired(better, none, fast, none)
    assert 25 < p["distance_gain_mm"] < 35 and p["distance_gain_ci"][0] > 20
    assert p["distance_above"] and p["falls_at_most"] and not p["falls_below"] and p["dominates"]
    assert p["fall_rate_change_ci"] == [0.0, 0.0]
    # A fall where the safest stood is not "at most"; no gain is not "above".
    one = np.arange(64) == 3
    assert not stats.compare_paired(better, one, fast, none)["falls_at_most"]
    assert not stats.compare_paired(fast, none, fast, none)["dominates"]
    # Safer than a gait that falls in 20 of 64, at the same distance: dominates on falls.
    risky = np.arange(64) < 20
    q = stats.compare_paired(fast, none, fast, risky)
    assert q["falls_below"] and not q["distance_above"] and q["dominates"]
    with pytest.raises(ValueError, match="paired values"):
        stats.compare_paired(fast[:3], none, fast, none)


def test_the_fastest_and_the_safest_gait():
    rows = [{"controller": "a", "distance_mm": 1000.0, "falls": 2},
            {"controller": "b", "distance_mm": 800.0, "falls": 0},
            {"controller": "c", "distance_mm": 900.0, "falls": 0},
            {"controller": "d", "distance_mm": 1100.0, "falls": 7}]
    fastest, safest = stats.fastest_and_safest(rows)
    assert fastest["controller"] == "d" and safest["controller"] == "c"  # ties: farther
    with pytest.raises(ValueError, match="rows"):
        stats.fastest_and_safest([])


def test_world_seeds_new_each_generation_or_common_and_the_archives_apart():
    # Today's default: evolve draws 1 * 100_003 + generation (selection.TRAIN_BASE).
    assert [selection.train_seed(g) for g in range(3)] == [100_003, 100_004, 100_005]
    assert {selection.train_seed(g, crn=True) for g in range(50)} == {100_003}
    fresh = {selection.reeval_seed(g) for g in range(4096)}
    train = {selection.train_seed(g) for g in range(4096)}
    assert len(fresh) == 4096 and not fresh & (train | {500, 1000})


def test_order_is_the_final_choices_rule():
    rng = np.random.default_rng(5)
    val = np.stack([rng.integers(0, 4, 40) * 100.0, rng.integers(0, 3, 40) / 4,
                    rng.random(40)], 1).astype(np.float32)  # ties on both columns
    # bit for bit the order `steer evolve` chose by before the archive
    np.testing.assert_array_equal(selection.order(val), np.lexsort((-val[:, 0], val[:, 1])))
    filled = np.ones(40, bool)
    filled[np.argmin(val[:, 1])] = False
    assert selection.order(val, filled)[-1] == np.argmin(val[:, 1])


def test_as_safe_as_the_safest_takes_the_farthest_that_falls_no_more():
    val = np.array([[900, 0.25, 0], [1500, 0.125, 0], [1200, 0.0, 0], [2000, 0.5, 0],
                    [1300, 0.125, 0]], np.float32)
    np.testing.assert_array_equal(selection.order_under(val, 0.125), [1, 4, 2, 0, 3])
    np.testing.assert_array_equal(selection.order_under(val, -1.0), selection.order(val))


def test_the_oracle_takes_per_world_the_farthest_gait_that_did_not_fall():
    d = np.array([[100.0, 300.0, 50.0], [200.0, 100.0, 80.0]])
    f = np.array([[False, True, True], [True, False, True]])
    dist, fell, pick = stats.oracle(d, f)
    np.testing.assert_array_equal(pick, [0, 1, 1])  # world 2: both fell, the farther
    np.testing.assert_array_equal(dist, [100.0, 100.0, 80.0])
    np.testing.assert_array_equal(fell, [False, False, True])
    with pytest.raises(ValueError, match="oracle"):
        stats.oracle(d, f[:, :2])


def test_the_archive_keeps_the_best_k_and_their_running_means():
    a = selection.empty(2, 3)
    assert len(selection.members(a)) == 0 and selection.record(a, "xyz") == []
    genes = np.array([[1, 1, 1], [2, 2, 2], [3, 3, 3]], np.float32)
    obj = np.array([[1000.0, 0.5, 0.1], [900.0, 0.0, 0.2], [1100.0, 0.0, 0.3]])
    a = selection.admit(a, genes, obj)  # no falls first, then the farther: 3, then 2
    np.testing.assert_array_equal(selection.members(a), genes[[2, 1]])
    np.testing.assert_array_equal(a.counts, [1, 1])
    # Re-scored on fresh worlds: gene 3 falls in half of them, so gene 2 leads.
    a = selection.update(a, np.array([[700.0, 0.5, 0.5], [1000.0, 0.0, 0.4]]))
    np.testing.assert_array_equal(selection.members(a), genes[[1, 2]])
    np.testing.assert_allclose(a.objectives, [[950.0, 0.0, 0.3], [900.0, 0.25, 0.4]])
    np.testing.assert_array_equal(a.counts, [2, 2])
    # A candidate equal to a member is left out (its worlds may be ones the mean holds: with
    # crn every generation's training worlds are the same), as is a repeat within one call; a
    # new one competes: no falls, so it goes before gene 3.
    a = selection.admit(a, np.array([[2, 2, 2], [4, 4, 4], [5, 5, 5], [5, 5, 5]], np.float32),
                        np.array([[9999.0, 0.0, 0.6], [5000.0, 0.75, 0.0], [800.0, 0.0, 0.1],
                                  [800.0, 0.0, 0.1]]))
    np.testing.assert_array_equal(selection.members(a), [[2, 2, 2], [5, 5, 5]])
    np.testing.assert_allclose(a.objectives, [[950.0, 0.0, 0.3], [800.0, 0.0, 0.1]])
    np.testing.assert_array_equal(a.counts, [2, 1])
    rec = selection.record(a, ("distance_mm", "fallen_share", "vibration_g"))
    assert rec[0] == {"genes": [2.0, 2.0, 2.0], "distance_mm": 950.0, "fallen_share": 0.0,
                      "vibration_g": pytest.approx(0.3), "world_sets": 2}
    a = selection.update(a, np.array([[950.0, 0.0, 0.3], [1300.0, 0.0, 0.1]]))
    np.testing.assert_array_equal(selection.members(a), [[5, 5, 5], [2, 2, 2]])  # now farther
    np.testing.assert_array_equal(a.counts, [2, 3])
    np.testing.assert_allclose(a.objectives[:, 0], [1050.0, 950.0])


def test_an_archive_larger_than_its_candidates_keeps_empty_slots_last():
    a = selection.admit(selection.empty(3, 2), np.array([[1, 0]], np.float32),
                        np.array([[500.0, 0.0, 0.1]]))
    np.testing.assert_array_equal(a.counts, [1, 0, 0])
    a = selection.update(a, np.array([[700.0, 0.0, 0.3], [0, 0, 0], [9e9, 0, 0]]))
    np.testing.assert_array_equal(a.counts, [2, 0, 0])  # empty slots' rows are ignored
    np.testing.assert_allclose(a.objectives, [[600.0, 0.0, 0.2], [0, 0, 0], [0, 0, 0]])


def test_the_final_choices_candidates_are_the_population_then_the_archives_others():
    final = np.array([[1, 1], [2, 2]], np.float32)
    a = selection.admit(selection.empty(2, 2), np.array([[2, 2], [3, 3]], np.float32),
                        np.array([[900.0, 0.0, 0.1], [800.0, 0.0, 0.1]]))
    genes, source = selection.candidates(final, a)
    np.testing.assert_array_equal(genes, [[1, 1], [2, 2], [3, 3]])
    assert list(source) == ["population", "population", "archive"]
    genes, source = selection.candidates(final, None)  # no archive: today's final population
    np.testing.assert_array_equal(genes, final)
    assert list(source) == ["population"] * 2
