"""Turning gaits found by the project's optimisers, and path following that blends them with a
straight gait (docs/closed-loop.md, "Turning gaits"): ``mjx-gait steer turn`` and ``mjx-gait
steer course`` (the parsers are `mjx_gait/steer.py`'s); `course` is `loop/course.py`.

`turn`: per family, NSGA-II (`opt/search.py`, `nsga2.make`) over the 8 genes of a turning gait
(the 7 CPG genes, repaired by the genome space, and s in [0, 1], clipped), each candidate run
at +s and at its mirror -s by `ChunkedSim.rollout` with `supervisors.CONSTANT` on the flat
floor, maximising the weaker turn (min of the registry's ``turn_rate`` at +s and minus it at
-s) and the smaller path speed (`measures.path_speed_mm_s`); the chosen gait is the best
turner of every evaluation at or above ``--speed-mm-s``; then the straight gait (s = 0, +-1)
and the chosen gait (+-s, 0) are measured again together. `course`: the 2 m square
or the waypoint course (:data:`COURSE`), before (the straight gait with the waypoint PI
steering, `steer path`'s controller) and after (`blend.BLEND_WAYPOINTS`: the same PI's u
blends the straight and the turning gait), each one robot's rollout.
"""

from __future__ import annotations

import dataclasses
import json
import time

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait.loop import measures as ms
from mjx_gait.loop import simulator
from mjx_gait.loop.options import TurnOptions
from mjx_gait.opt import search
from mjx_gait.sim import genome as genome_lib

GENE_NAMES = genome_lib.GENES + ("s",)  # the CPG genes, then the steering input
#: The search's objectives (deg/s, mm/s; both maximised): the weaker of the +s / -s turns
#: (the registry's turn_rate) and the smaller path speed.
OBJECTIVES = ("turn_rate", "path_speed")
FORMAT = "mjx_gait turning gaits 1"


@dataclasses.dataclass(frozen=True, eq=False)
class TurnSpace(search.Box):
    """The turning gait's 8 genes: the robot's genome space (`genome.space(spec)`: box and
    repair; `spec` None: the ERS-7's, eq. 4) for the first 7, s clipped to [0, 1]."""

    spec: object = None

    def repair(self, x):
        from mjx_gait.sim import genome
        sp = genome.space(self.spec)
        g = sp.repair(sp.clip(x[..., :7]))
        return jnp.concatenate([g, jnp.clip(x[..., 7:], 0.0, 1.0)], -1)


def turn_space(robot: str | None = None) -> TurnSpace:
    """The turning genes of `robot` (a name or robot.yaml path; None or the ERS-7: the
    paper's genome space)."""
    from mjx_gait.sim import genome, model
    from mjx_gait.sim import robot as robot_lib
    spec = None
    if robot is not None:
        r = model.robot_of(simulator.options_of(robot))
        spec = None if robot_lib.is_paper_robot(r) else r.genome
    sp = genome.space(spec)
    return TurnSpace(np.append(sp.lower, 0.0), np.append(sp.upper, 1.0), GENE_NAMES, spec)


def measure(cs, t, family, genomes, steers, gain=0.5):
    """Closed-loop constant runs of genomes (N, 7) at steering inputs (N,) in `family`:
    {turn_rate_deg_s (the registry's), yaw_slope_deg_s (`measures.yaw_rate_deg_s`, the last two
    thirds), path_speed_mm_s, velocity_mm_s (+x of the start heading), vibration_g, fallen}."""
    from mjx_gait.sim import objectives
    from mjx_gait.loop import closedloop, supervisors as sv
    g = np.asarray(genomes, np.float32)
    s = np.asarray(steers, np.float32)
    out, _ = cs.rollout(sv.CONSTANT, closedloop.LoopOptions(gait=family, steer_gain=gain), g,
                        sv.constant_params(g, s))
    f, m = simulator.measures(out, cs, t)
    quat = np.asarray(f["torso_quat"])
    win = ms.period_samples(g, family, t.sample_period_s)
    speed = ms.path_speed_mm_s(np.asarray(f["com"])[..., :2],
                                    np.asarray(objectives.yaw_deg(quat)), win, t.sample_period_s)
    turn = np.asarray(objectives.stack(m, ("turn_rate", "vibration")))
    return {"turn_rate_deg_s": turn[:, 0], "yaw_slope_deg_s": ms.yaw_rate_deg_s(
                quat, t.sample_period_s), "path_speed_mm_s": speed,
            "velocity_mm_s": np.asarray(m.velocity), "vibration_g": turn[:, 1],
            "fallen": np.asarray(m.fallen)}


def radius_mm(turn_deg_s, speed_mm_s):
    """Turning radius v / w (mm) of a turn rate (deg/s) at a path speed (mm/s); inf where
    the gait does not turn that way (turn <= 0)."""
    w = np.radians(np.asarray(turn_deg_s, np.float64))
    return np.where(w > 0, np.asarray(speed_mm_s, np.float64) / np.where(w > 0, w, 1.0), np.inf)


def blend_runs(x, straight, levels=(1.0,)):
    """The runs that score candidates x (C, 8) at the blend levels u_1..u_K in (0, 1] and their
    mirrors: genomes (2 K C, 7) straight + u (g - straight) (g itself at u = 1) and steers
    (2 K C,) u s, then the same at -u s; level-major (+u_1 of every candidate, ..., +u_K,
    then -u_1, ...). The course's blend (`blend.blend_command`) at |u| = u_k."""
    from mjx_gait.loop import blend
    g, s = x[:, :7], x[:, 7]
    straight = None if straight is None else np.asarray(straight, np.float32)
    gs = [g if u == 1.0 else straight + np.float32(u) * (g - straight) for u in levels]
    ss = [s if u == 1.0 else np.float32(u) * s for u in levels]
    return np.concatenate(gs + gs), np.concatenate(ss + [blend.mirror(v) for v in ss])


def blend_scores(turn, speed, levels=(1.0,)):
    """The turn and speed objectives of C candidates from their :func:`blend_runs` (turn rates
    deg/s and path speeds mm/s, (2 K C,)): the weakest turn, min over the levels u of
    min(turn(+u), -turn(-u)) / u (deg/s: what a gait that turns in proportion to u turns at
    u = 1; a gait that turns only at u = 1 scores its weak middle), and the smallest path
    speed over all runs. Returns (C,), (C,), and the weaker turns per level (K, C) deg/s."""
    k = len(levels)
    t = np.reshape(turn, (2, k, -1))
    weak = np.minimum(t[0], -t[1])
    per_u = np.stack([w if u == 1.0 else w / np.float32(u) for w, u in zip(weak, levels)])
    return per_u.min(0), np.reshape(speed, (2 * k, -1)).min(0), weak


def search_family(family, seconds, population, generations, seed=0, gain=0.5, log=print,
                  curvature=False, straight=None, blend_u=(1.0,), robot=None):
    """NSGA-II over turning gaits of `family`, each candidate run at +s and at its mirror -s
    (one batch): objectives min(turn rate at +s, -turn rate at -s) (deg/s: the weaker of its
    two turns, so a gait that drifts one way does not pass for a turner) and the smaller path
    speed (mm/s); with `curvature` a third, that weaker turn over the larger path speed (1/m,
    the speed clipped below at 10 mm/s: the tight turners, which the two others let the
    search drop for fast ones); fallen if either run fell. With `blend_u` levels other than
    (1,), each candidate is run at every level's blend with `straight` (7,) and its mirror
    (:func:`blend_runs`) and the turn objective is :func:`blend_scores`' weakest turn / u.
    Returns every evaluation: (x (E, 8), objectives (E, 2 or 3), fallen (E,), extra {"left",
    "right" (E,) deg/s at the largest level, "vibration" (E,) g, "levels" (E, K) the weaker
    turn per level, deg/s}). `robot`: a name or robot.yaml path (None: the ERS-7)."""
    from mjx_gait.opt import ga, nsga2
    from mjx_gait.opt.algorithm import Problem
    cs, t = simulator.shared(seconds, robot)
    num_m = 3 if curvature else 2
    levels = tuple(float(u) for u in blend_u)
    if levels != (1.0,) and straight is None:
        raise ValueError("blend_u: levels below 1 need the straight gait (straight)")
    top = int(np.argmax(levels))
    problem = Problem(1, np.full((1, num_m), 1.0 / num_m, np.float32),
                      -np.ones(num_m, np.float32), turn_space(robot))
    algo = nsga2.make(problem, ga.GAOptions(population=population, generations=generations))
    extra = []

    def evaluate(x):
        c = len(x)
        r = measure(cs, t, family, *blend_runs(x, straight, levels), gain)
        turn, speed = r["turn_rate_deg_s"], r["path_speed_mm_s"]
        weak, slow, per_u = blend_scores(turn, speed, levels)
        cols = [weak, slow]
        if curvature:
            cols.append(1e3 * np.radians(cols[0]) / np.maximum(
                np.reshape(speed, (2 * len(levels), c)).max(0), 10.0))
        obj = np.stack(cols, 1)
        fallen = np.reshape(r["fallen"], (-1, c)).any(0) | ~np.all(np.isfinite(obj), 1)
        left = turn[top * c:(top + 1) * c]
        right = turn[(len(levels) + top) * c:(len(levels) + top + 1) * c]
        extra.append((left, right, np.reshape(r["vibration_g"], (-1, c)).max(0), per_u.T))
        return np.nan_to_num(obj, nan=-1e3), fallen

    gens = search.minimize(algo, problem, evaluate, generations, jax.random.key(seed),
                           log=(lambda s: log(f"{family}: {s}")) if log else None)
    x = np.concatenate([g.candidates for g in gens])
    ex = {k: np.concatenate([e[i] for e in extra]) for i, k in
          enumerate(("left", "right", "vibration", "levels"))}
    return (x, np.concatenate([g.objectives for g in gens]),
            np.concatenate([g.fallen for g in gens]), ex)


def choose(x, obj, fallen, speed_mm_s, by="rate"):
    """Index of the best turner among the evaluations that did not fall and whose path speed
    is at least speed_mm_s (None if there is none): by "rate", the largest turn rate; by
    "radius", the smallest turning radius (`radius_mm` of the turn rate at the path speed)."""
    ok = ~np.asarray(fallen) & (obj[:, 1] >= speed_mm_s)
    if not ok.any():
        return None
    key = obj[ok, 0] if by == "rate" else -radius_mm(obj[ok, 0], obj[ok, 1])
    return int(np.flatnonzero(ok)[np.argmax(key)])


def front_rows(x, obj, fallen, extra):
    """The non-dominated evaluations in turn rate and path speed (both maximised), by speed."""
    mask = search.pareto_mask(-obj[:, :2], fallen)
    _, first = np.unique(x, axis=0, return_index=True)  # an elite evaluated again: once
    mask[np.setdiff1d(np.arange(len(x)), first)] = False
    idx = np.flatnonzero(mask)
    idx = idx[np.argsort(obj[idx, 1])]
    return [{"turn_rate_deg_s": float(obj[i, 0]), "path_speed_mm_s": float(obj[i, 1]),
             "left_deg_s": float(extra["left"][i]), "right_deg_s": float(extra["right"][i]),
             "radius_mm": _finite(radius_mm(obj[i, 0], obj[i, 1])),
             "vibration_g": float(extra["vibration"][i]), "genome": [round(float(v), 4) for v in x[i, :7]],
             "steer": round(float(x[i, 7]), 4)} for i in idx]


def turn(opts: TurnOptions, log=print) -> dict:
    """``steer turn``: the search per family, the front, the chosen gait and its checks (printed);
    writes and returns the result file's contents (`FORMAT`)."""
    t0 = time.perf_counter()
    straight = straight_gait(opts)
    log(simulator.header(opts.robot))
    res = {"format": FORMAT, "settings": {
        "families": list(opts.family), "speed_mm_s": opts.speed_mm_s,
        "population": opts.population, "generations": opts.generations,
        "seconds": opts.seconds, "seed": opts.seed, "gain": opts.gain,
        "straight": straight.tolist(), "algorithm": "nsga2", "choose": opts.choose,
        "objectives": ["min(turn_rate at +s, -turn_rate at -s) (deg/s, max)",
                       "min(path_speed at +s, at -s) (mm/s, max)"] + (
            ["that turn rate / max(path speeds, 10 mm/s) (1/m, max)"] if opts.curvature
            else [])}, "gaits": {}}
    levels = tuple(opts.blend_u)
    if levels != (1.0,):  # the defaults' file unchanged
        res["settings"]["blend_u"] = list(levels)
        res["settings"]["objectives"][0] = (
            "min over u in blend_u of min(turn_rate at +u, -turn_rate at -u) / u (deg/s, max)")
    if opts.seeds > 1:
        res["settings"]["seeds"] = opts.seeds
    if opts.robot != TurnOptions.robot:  # another robot's file says so (the ERS-7's unchanged)
        res["settings"]["robot"] = opts.robot
    for fam in opts.family:
        x, obj, fallen, extra = search_family(fam, opts.seconds, opts.population,
                                              opts.generations, opts.seed, opts.gain, log,
                                              curvature=opts.curvature, straight=straight,
                                              blend_u=levels, robot=opts.robot)
        front = front_rows(x, obj, fallen, extra)
        log(f"{fam}: front of {len(x)} evaluations ({int(fallen.sum())} fell): "
              "turn_rate_deg_s (min of +s, -(-s)) path_speed_mm_s (min)  at +s / -s deg/s  "
              "radius_mm  vibration_g  genome; s")
        for r in front:
            log(f"  {r['turn_rate_deg_s']:+7.2f} {r['path_speed_mm_s']:7.1f}  "
                  f"{r['left_deg_s']:+6.2f} / {r['right_deg_s']:+6.2f}  "
                  f"{float('inf') if r['radius_mm'] is None else r['radius_mm']:6.0f}  "
                  f"{r['vibration_g']:.3f}  "
                  f"{','.join(f'{v:g}' for v in r['genome'])}; {r['steer']:.3f}")
        i = choose(x, obj, fallen, opts.speed_mm_s, opts.choose)
        entry = {"front": front, "evaluations": int(len(x)), "fallen": int(fallen.sum())}
        if i is None:
            log(f"{fam}: no gait at or above {opts.speed_mm_s:g} mm/s that did not fall")
            entry["chosen"] = None
            res["gaits"][fam] = entry
            if opts.seeds > 1:
                entry["over_seeds"] = over_seeds(opts, fam, None, straight, log)
            continue
        g, s = x[i, :7], float(x[i, 7])
        cs, t = simulator.shared(opts.seconds, opts.robot)
        gs = np.stack([straight, straight, straight, g, g, g])
        ss = np.array([0.0, 1.0, -1.0, s, -s, 0.0], np.float32)
        m = measure(cs, t, fam, gs, ss, opts.gain)
        names = ["straight s=0", "straight s=+1", "straight s=-1", "turning +s", "turning -s",
                 "turning s=0"]
        check = {n: {k: (bool(v[j]) if k == "fallen" else round(float(v[j]), 3))
                     for k, v in m.items()} for j, n in enumerate(names)}
        left, right = m["turn_rate_deg_s"][3], m["turn_rate_deg_s"][4]
        entry.update({"chosen": {"genome": [float(v) for v in g], "steer": s,
                                 "turn_rate_deg_s": float(obj[i, 0]),
                                 "path_speed_mm_s": float(obj[i, 1]),
                                 "radius_mm": _finite(radius_mm(obj[i, 0], obj[i, 1]))},
                      "check": check, "mirror_sum_deg_s": float(left + right),
                      # v / w of the mean |turn| at the mean path speed, s = +-1 / +-s
                      "straight_radius_mm": _pair_radius(m, 1, 2),
                      "turning_radius_mm": _pair_radius(m, 3, 4),
                      "straight_drift_deg_s": float(m["turn_rate_deg_s"][0]),
                      "turning_drift_deg_s": float(m["turn_rate_deg_s"][5])})
        if levels != (1.0,):  # the chosen gait's weaker turn at each level (deg/s, unscaled)
            entry["chosen"]["blend_turn_deg_s"] = {f"{u:g}": round(float(v), 3) for u, v in
                                                   zip(levels, extra["levels"][i])}
        res["gaits"][fam] = entry
        log(f"{fam}: chosen {','.join(f'{v:.3g}' for v in g)}; s {s:.3f}: "
              f"{obj[i, 0]:+.2f} deg/s at {obj[i, 1]:.1f} mm/s (radius "
              f"{radius_mm(obj[i, 0], obj[i, 1]):.0f} mm)")
        log("  run              turn_rate  yaw_slope  path_speed  velocity  vib_g  fallen")
        for n, row in check.items():
            log(f"  {n:15s} {row['turn_rate_deg_s']:+9.2f} {row['yaw_slope_deg_s']:+10.2f} "
                  f"{row['path_speed_mm_s']:11.1f} {row['velocity_mm_s']:9.1f} "
                  f"{row['vibration_g']:6.3f}  {row['fallen']}")
        log(f"  mirror: turning +s {left:+.2f}, -s {right:+.2f} deg/s, sum {left + right:+.2f} "
              f"(drift at s = 0: the straight gait {m['turn_rate_deg_s'][0]:+.2f}, the turning "
              f"genome {m['turn_rate_deg_s'][5]:+.2f})")
        if opts.seeds > 1:
            entry["over_seeds"] = over_seeds(opts, fam, entry["chosen"], straight, log)
    res["wall_s"] = time.perf_counter() - t0
    from mjx_gait.app import safeio
    safeio.atomic_write(opts.out, json.dumps(res, indent=1) + "\n")
    log(f"wrote {opts.out}")
    return res


def straight_gait(opts: TurnOptions) -> np.ndarray:
    """The straight gait (7,) of `steer turn`: --straight; left at its default, the robot's
    slow default gait (`switching.default_gaits`, its last: on the ERS-7 the default itself,
    STEER_GENOME)."""
    from mjx_gait.loop import switching
    from mjx_gait.loop.options import TurnOptions as _T
    if tuple(opts.straight) == _T().straight:
        return switching.default_gaits(opts.robot)[-1]
    return np.asarray(opts.straight, np.float32)


def _pair_radius(m, i, j):
    """Radius (mm) of runs i (left) and j (right, mirrored) of `measure`: the mean |turn| at
    the mean path speed."""
    w = 0.5 * (m["turn_rate_deg_s"][i] - m["turn_rate_deg_s"][j])
    return _finite(radius_mm(w, 0.5 * (m["path_speed_mm_s"][i] + m["path_speed_mm_s"][j])))


def _finite(v):
    """float(v), None where it is not finite (JSON has no inf)."""
    v = float(v)
    return v if np.isfinite(v) else None




def over_seeds(opts: TurnOptions, family, first, straight, log=print) -> dict:
    """`--seeds N`: the search of `family` again with seeds seed + 1 .. seed + N - 1; the
    chosen gait of each (`choose`, `first` the seed's own) and the mean and spread (sample
    standard deviation, ddof 1) of its turn rate (deg/s, the search's turn objective) and
    path speed (mm/s) over the seeds that found one."""
    rows = [{"seed": opts.seed, **_brief(first)}]
    for k in range(1, opts.seeds):
        x, obj, fallen, _ = search_family(family, opts.seconds, opts.population,
                                          opts.generations, opts.seed + k, opts.gain, log,
                                          curvature=opts.curvature, straight=straight,
                                          blend_u=tuple(opts.blend_u), robot=opts.robot)
        i = choose(x, obj, fallen, opts.speed_mm_s, opts.choose)
        rows.append({"seed": opts.seed + k, **_brief(None if i is None else {
            "genome": [float(v) for v in x[i, :7]], "steer": float(x[i, 7]),
            "turn_rate_deg_s": float(obj[i, 0]), "path_speed_mm_s": float(obj[i, 1])})})
    found = [r for r in rows if r["turn_rate_deg_s"] is not None]
    out = {"seeds": rows, "found": len(found)}
    for key in ("turn_rate_deg_s", "path_speed_mm_s"):
        v = np.array([r[key] for r in found], np.float64)
        out[key] = {"mean": float(v.mean()) if len(v) else None,
                    "std": float(v.std(ddof=1)) if len(v) > 1 else None}
    tr, sp = out["turn_rate_deg_s"], out["path_speed_mm_s"]
    log(f"{family}: over {opts.seeds} seeds, {len(found)} found a gait: turn rate "
        + ("-" if tr["mean"] is None else f"{tr['mean']:+.2f}")
        + ("" if tr["std"] is None else f" +- {tr['std']:.2f}") + " deg/s, path speed "
        + ("-" if sp["mean"] is None else f"{sp['mean']:.1f}")
        + ("" if sp["std"] is None else f" +- {sp['std']:.1f}") + " mm/s (mean +- sd)")
    return out


def _brief(chosen):
    """A chosen gait's genome, steer, turn rate and path speed (None each without one)."""
    keys = ("genome", "steer", "turn_rate_deg_s", "path_speed_mm_s")
    return {k: None if chosen is None else chosen[k] for k in keys}
