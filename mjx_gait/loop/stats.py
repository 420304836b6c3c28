"""Confidence intervals over worlds and domination outside them (numpy only, pure functions).

A controller's held-out result is a mean over K worlds (distance, mm; the fall indicator,
whose mean is the fall rate). `bootstrap_mean` gives the percentile bootstrap interval of such
a mean (Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993, ch. 13: resample the K
worlds with replacement, take the mean, read the interval off the resampled means'
percentiles). The resampling is seeded, so an interval is a pure function of the values: two
controllers scored on the same K worlds get the same resampled world sets (paired, common
random numbers), and a rerun gives the same numbers.

One known limit of the percentile bootstrap: a controller that never fell has the interval
[0, 0] (every resample is fall-free), though with K = 64 worlds a fall rate up to
1 - 0.025^(1/64) = 5.6 % is consistent with none seen (the exact Clopper-Pearson bound). The
domination test below compares intervals only, so two fall-free controllers tie on falls.
"""

from __future__ import annotations

import numpy as np

RESAMPLES = 2000
LEVEL = 0.95
SEED = 0


def bootstrap_mean(values, resamples: int = RESAMPLES, level: float = LEVEL,
                   seed: int = SEED):
    """The mean over the last axis and its percentile bootstrap interval.

    Args:
      values: (..., K) one value per world (rows share the resampled worlds: paired).
      resamples: B, resampled world sets.
      level: the interval's coverage (0.95: the 2.5th and 97.5th percentiles).
      seed: the resampling's random seed (numpy's default_rng).

    Returns:
      (mean, lo, hi), each of shape (...) float64.
    """
    x = np.asarray(values, np.float64)
    k = x.shape[-1]
    if k == 0:
        raise ValueError("values: need at least one world")
    if not 0 < level < 1:
        raise ValueError(f"level: must be in (0, 1), got {level}")
    idx = np.random.default_rng(seed).integers(0, k, (resamples, k))  # (B, K) world indices
    means = x[..., idx].mean(-1)  # (..., B)
    lo, hi = np.percentile(means, [50 * (1 - level), 50 * (1 + level)], axis=-1)
    return x.mean(-1), lo, hi


def intervals(distance_mm, fallen, **kw) -> dict:
    """A controller's per-world distance (K,) mm and fall indicator (K,) bool as the held-out
    row's new keys: distance_mm_ci [lo, hi] (mm), fall_rate (share of worlds fallen) and
    fall_rate_ci [lo, hi]; both from the same resampled worlds. kw: `bootstrap_mean`'s."""
    mean, lo, hi = bootstrap_mean(np.stack([np.asarray(distance_mm, np.float64),
                                            np.asarray(fallen, np.float64)]), **kw)
    return {"distance_mm_ci": [float(lo[0]), float(hi[0])], "fall_rate": float(mean[1]),
            "fall_rate_ci": [float(lo[1]), float(hi[1])]}


def compare(a: dict, fastest: dict, safest: dict) -> dict:
    """Does controller `a` dominate the single gaits outside the intervals?

    The issue's definition: a's distance >= the best single gait's (`fastest`) and its falls
    <= the safest gait's (`safest`), one of them strictly, both outside the intervals. Outside
    the intervals: "at least" means a's whole interval lies at or above the other's (distance:
    a's lo >= fastest's hi; falls: a's hi <= safest's lo), "strictly" that it lies above it
    (lo > hi; hi < lo). So two fall-free controllers ([0, 0] each) tie on falls, and then a
    must go strictly farther outside the intervals.

    Args:
      a, fastest, safest: rows with distance_mm_ci and fall_rate_ci ([lo, hi] each).

    Returns:
      {distance_at_least, distance_above, falls_at_most, falls_below, dominates}: bools.
    """
    a_d, f_d = a["distance_mm_ci"], fastest["distance_mm_ci"]
    a_f, s_f = a["fall_rate_ci"], safest["fall_rate_ci"]
    out = {"distance_at_least": bool(a_d[0] >= f_d[1]), "distance_above": bool(a_d[0] > f_d[1]),
           "falls_at_most": bool(a_f[1] <= s_f[0]), "falls_below": bool(a_f[1] < s_f[0])}
    out["dominates"] = (out["distance_at_least"] and out["falls_at_most"]
                        and (out["distance_above"] or out["falls_below"]))
    return out


def dominates(a: dict, fastest: dict, safest: dict) -> bool:
    """`compare(a, fastest, safest)["dominates"]`."""
    return compare(a, fastest, safest)["dominates"]


def fastest_and_safest(rows) -> tuple:
    """The reference single gaits among held-out rows (dicts with distance_mm, falls): the
    fastest (the longest mean distance) and the safest (the fewest falls, then the longest
    distance). Returns (fastest row, safest row)."""
    rows = list(rows)
    if not rows:
        raise ValueError("rows: need at least one single gait")
    fastest = max(rows, key=lambda r: r["distance_mm"])
    safest = min(rows, key=lambda r: (r["falls"], -r["distance_mm"]))
    return fastest, safest


def versus_single_gaits(row: dict, singles) -> dict:
    """A controller's held-out row against the single gaits' rows of the same worlds: the
    fastest's and the safest's names (`fastest_and_safest`) and `compare`'s verdicts."""
    fastest, safest = fastest_and_safest(singles)
    return {"fastest": fastest["controller"], "safest": safest["controller"],
            **compare(row, fastest, safest)}


def compare_paired(a_distance, a_fallen, fastest_distance, safest_fallen, **kw) -> dict:
    """`compare`'s verdicts on the per-world differences (paired: the controllers ran on the
    same K worlds), the test that fits common worlds: the worlds' own spread (a floor that
    slows every controller) cancels, so a gain is judged against its own spread only.

    The intervals are `bootstrap_mean`'s of a's distance minus the fastest's, world by world
    (mm), and of a's fall indicator minus the safest's. "At least" means the interval lies at
    or above 0 (distance: lo >= 0; falls: hi <= 0), "strictly" that it excludes 0 (lo > 0;
    hi < 0); dominates: both "at least" and one strictly. Two fall-free controllers tie on
    falls ([0, 0]), as in `compare`.

    Args:
      a_distance, a_fallen: (K,) controller a's distance (mm) and fall indicator per world.
      fastest_distance: (K,) the fastest single gait's distance, the same worlds.
      safest_fallen: (K,) the safest single gait's fall indicator, the same worlds.
      kw: `bootstrap_mean`'s.

    Returns:
      {distance_gain_mm, distance_gain_ci, fall_rate_change, fall_rate_change_ci,
      distance_at_least, distance_above, falls_at_most, falls_below, dominates}.
    """
    values = [np.asarray(v, np.float64) for v in (a_distance, fastest_distance, a_fallen,
                                                  safest_fallen)]
    if len({v.shape for v in values}) != 1 or values[0].ndim != 1:
        raise ValueError("paired values: need four (K,) arrays of one K (the same worlds), got "
                         f"shapes {[v.shape for v in values]}")
    dd, df = values[0] - values[1], values[2] - values[3]
    mean, lo, hi = bootstrap_mean(np.stack([dd, df]), **kw)
    out = {"distance_gain_mm": float(mean[0]), "distance_gain_ci": [float(lo[0]), float(hi[0])],
           "fall_rate_change": float(mean[1]), "fall_rate_change_ci": [float(lo[1]), float(hi[1])],
           "distance_at_least": bool(lo[0] >= 0), "distance_above": bool(lo[0] > 0),
           "falls_at_most": bool(hi[1] <= 0), "falls_below": bool(hi[1] < 0)}
    out["dominates"] = (out["distance_at_least"] and out["falls_at_most"]
                        and (out["distance_above"] or out["falls_below"]))
    return out


def oracle(distance_mm, fallen):
    """The bound of a supervisor that picks one single gait per world knowing the floor: in
    each world the farthest gait that did not fall there (the farthest when every gait fell).
    A bound on choosing, not a controller (mid-run switches can beat it or lose to it).

    Args:
      distance_mm, fallen: (G, K) each single gait's distance and fall indicator per world.

    Returns:
      (distance (K,) mm, fallen (K,) bool, choice (K,) the gait index per world).
    """
    d, f = np.asarray(distance_mm, np.float64), np.asarray(fallen, bool)
    if d.ndim != 2 or d.shape != f.shape or not d.size:
        raise ValueError(f"oracle: need (G, K) distances and falls of one shape, got "
                         f"{d.shape} and {f.shape}")
    pick = np.where(f.all(0), d.argmax(0), np.where(f, -np.inf, d).argmax(0))
    k = np.arange(d.shape[1])
    return d[pick, k], f[pick, k], pick
