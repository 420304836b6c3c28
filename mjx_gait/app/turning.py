"""Turning gaits found by the project's optimisers, and path following that blends them with a
straight gait (docs/closed-loop.md, "Turning gaits"): ``mjx-gait steer turn`` and ``mjx-gait
steer course`` (the parsers are `mjx_gait.cli.steer_parser`'s).

    mjx-gait steer turn   [--family crawl,walk,trot] [--speed-mm-s 50] [--population 16]
                          [--generations 10] [--seconds 6] [--curvature] [--choose rate|radius]
                          [--out runs/turning.json]
    mjx-gait steer course [--course square|waypoints] [--turning runs/turning.json]
                          [--family crawl,...] [--run both|before|after] [--png FILE]
                          [--profile] [--clip FILE --family F]

`turn`: per family, NSGA-II (`opt/search.py`, `nsga2.make`) over the 8 genes of a turning gait
(the 7 CPG genes, repaired by the genome space, and s in [0, 1], clipped), each candidate run
at +s and at its mirror -s by `ChunkedSim.rollout` with `supervisors.CONSTANT` on the flat
floor, maximising the weaker turn (min of the registry's ``turn_rate`` at +s and minus it at
-s) and the smaller path speed (`sim.turning.path_speed_mm_s`); the chosen gait is the best
turner of every evaluation at or above ``--speed-mm-s``; then the straight gait (s = 0, +-1)
and the chosen gait (+-s, 0) are measured again together. `course`: the 2 m square
or the waypoint course (:data:`COURSE`), before (the straight gait with the waypoint PI
steering, `steer path`'s controller) and after (`sim.turning.BLEND_WAYPOINTS`: the same PI's u
blends the straight and the turning gait), each one robot's rollout.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import cli
from mjx_gait.app import steer
from mjx_gait.opt import search
from mjx_gait.sim import genome as genome_lib

#: The waypoint course (m): turns left 60, right 120, left 90, left 120 degrees on 6.1 m.
COURSE = np.array([[0.0, 0.0], [1.2, 0.0], [1.8, 1.04], [2.55, -0.26], [3.59, 0.34],
                   [2.72, 0.84]], np.float32)
GENE_NAMES = genome_lib.GENES + ("s",)  # the CPG genes, then the steering input
#: The search's objectives (deg/s, mm/s; both maximised): the weaker of the +s / -s turns
#: (the registry's turn_rate) and the smaller path speed.
OBJECTIVES = ("turn_rate", "path_speed")
FORMAT = "mjx_gait turning gaits 1"


@dataclasses.dataclass(frozen=True, eq=False)
class TurnSpace(search.Box):
    """The turning gait's 8 genes: the robot's genome space (`genome.space()`: box, eq. 4
    repair) for the first 7, s clipped to [0, 1]."""

    def repair(self, x):
        from mjx_gait.sim import genome
        sp = genome.space()
        g = sp.repair(sp.clip(x[..., :7]))
        return jnp.concatenate([g, jnp.clip(x[..., 7:], 0.0, 1.0)], -1)


def turn_space() -> TurnSpace:
    from mjx_gait.sim import genome
    sp = genome.space()
    return TurnSpace(np.append(sp.lower, 0.0), np.append(sp.upper, 1.0), GENE_NAMES)


@functools.lru_cache(maxsize=4)
def _sim(seconds):
    """One `ChunkedSim` per duration (its compiled controllers are cached per supervisor)."""
    return steer._sim(seconds)


def measure(cs, t, family, genomes, steers, gain=0.5):
    """Closed-loop constant runs of genomes (N, 7) at steering inputs (N,) in `family`:
    {turn_rate_deg_s (the registry's), yaw_slope_deg_s (`steer.yaw_rate_deg_s`, the last two
    thirds), path_speed_mm_s, velocity_mm_s (+x of the start heading), vibration_g, fallen}."""
    from mjx_gait.sim import closedloop, objectives, supervisors as sv, turning
    g = np.asarray(genomes, np.float32)
    s = np.asarray(steers, np.float32)
    out, _ = cs.rollout(sv.CONSTANT, closedloop.LoopOptions(gait=family, steer_gain=gain), g,
                        sv.constant_params(g, s))
    f, m = steer._measures(out, cs, t)
    quat = np.asarray(f["torso_quat"])
    win = turning.period_samples(g, family, t.sample_period_s)
    speed = turning.path_speed_mm_s(np.asarray(f["com"])[..., :2],
                                    np.asarray(objectives.yaw_deg(quat)), win, t.sample_period_s)
    turn = np.asarray(objectives.stack(m, ("turn_rate", "vibration")))
    return {"turn_rate_deg_s": turn[:, 0], "yaw_slope_deg_s": steer.yaw_rate_deg_s(
                quat, t.sample_period_s), "path_speed_mm_s": speed,
            "velocity_mm_s": np.asarray(m.velocity), "vibration_g": turn[:, 1],
            "fallen": np.asarray(m.fallen)}


def radius_mm(turn_deg_s, speed_mm_s):
    """Turning radius v / w (mm) of a turn rate (deg/s) at a path speed (mm/s); inf where
    the gait does not turn that way (turn <= 0)."""
    w = np.radians(np.asarray(turn_deg_s, np.float64))
    return np.where(w > 0, np.asarray(speed_mm_s, np.float64) / np.where(w > 0, w, 1.0), np.inf)


def search_family(family, seconds, population, generations, seed=0, gain=0.5, log=print,
                  curvature=False):
    """NSGA-II over turning gaits of `family`, each candidate run at +s and at its mirror -s
    (one batch): objectives min(turn rate at +s, -turn rate at -s) (deg/s: the weaker of its
    two turns, so a gait that drifts one way does not pass for a turner) and the smaller path
    speed (mm/s); with `curvature` a third, that weaker turn over the larger path speed (1/m,
    the speed clipped below at 10 mm/s: the tight turners, which the two others let the
    search drop for fast ones); fallen if either run fell. Returns every evaluation: (x (E,
    8), objectives (E, 2 or 3), fallen (E,), extra {"left", "right" (E,) deg/s, "vibration"
    (E,) g})."""
    from mjx_gait.opt import ga, nsga2
    from mjx_gait.opt.algorithm import Problem
    from mjx_gait.sim import turning
    cs, t = _sim(seconds)
    num_m = 3 if curvature else 2
    problem = Problem(1, np.full((1, num_m), 1.0 / num_m, np.float32),
                      -np.ones(num_m, np.float32), turn_space())
    algo = nsga2.make(problem, ga.GAOptions(population=population, generations=generations))
    extra = []

    def evaluate(x):
        c = len(x)
        r = measure(cs, t, family, np.concatenate([x[:, :7], x[:, :7]]),
                    np.concatenate([x[:, 7], turning.mirror(x[:, 7])]), gain)
        turn, speed = r["turn_rate_deg_s"], r["path_speed_mm_s"]
        cols = [np.minimum(turn[:c], -turn[c:]), np.minimum(speed[:c], speed[c:])]
        if curvature:
            cols.append(1e3 * np.radians(cols[0]) / np.maximum(np.maximum(speed[:c], speed[c:]),
                                                              10.0))
        obj = np.stack(cols, 1)
        fallen = r["fallen"][:c] | r["fallen"][c:] | ~np.all(np.isfinite(obj), 1)
        extra.append((turn[:c], turn[c:], np.maximum(r["vibration_g"][:c],
                                                     r["vibration_g"][c:])))
        return np.nan_to_num(obj, nan=-1e3), fallen

    gens = search.minimize(algo, problem, evaluate, generations, jax.random.key(seed),
                           log=(lambda s: log(f"{family}: {s}")) if log else None)
    x = np.concatenate([g.candidates for g in gens])
    ex = {k: np.concatenate([e[i] for e in extra]) for i, k in
          enumerate(("left", "right", "vibration"))}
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


def cmd_turn(args):
    """``steer turn``: the search per family, the front, the chosen gait and its checks."""
    t0 = time.perf_counter()
    straight = np.asarray(args.straight, np.float32)
    res = {"format": FORMAT, "settings": {
        "families": list(args.family), "speed_mm_s": args.speed_mm_s,
        "population": args.population, "generations": args.generations,
        "seconds": args.seconds, "seed": args.seed, "gain": args.gain,
        "straight": straight.tolist(), "algorithm": "nsga2", "choose": args.choose,
        "objectives": ["min(turn_rate at +s, -turn_rate at -s) (deg/s, max)",
                       "min(path_speed at +s, at -s) (mm/s, max)"] + (
            ["that turn rate / max(path speeds, 10 mm/s) (1/m, max)"] if args.curvature
            else [])}, "gaits": {}}
    for fam in args.family:
        x, obj, fallen, extra = search_family(fam, args.seconds, args.population,
                                              args.generations, args.seed, args.gain,
                                              curvature=args.curvature)
        front = front_rows(x, obj, fallen, extra)
        print(f"{fam}: front of {len(x)} evaluations ({int(fallen.sum())} fell): "
              "turn_rate_deg_s (min of +s, -(-s)) path_speed_mm_s (min)  at +s / -s deg/s  "
              "radius_mm  vibration_g  genome; s")
        for r in front:
            print(f"  {r['turn_rate_deg_s']:+7.2f} {r['path_speed_mm_s']:7.1f}  "
                  f"{r['left_deg_s']:+6.2f} / {r['right_deg_s']:+6.2f}  "
                  f"{float('inf') if r['radius_mm'] is None else r['radius_mm']:6.0f}  "
                  f"{r['vibration_g']:.3f}  "
                  f"{','.join(f'{v:g}' for v in r['genome'])}; {r['steer']:.3f}")
        i = choose(x, obj, fallen, args.speed_mm_s, args.choose)
        entry = {"front": front, "evaluations": int(len(x)), "fallen": int(fallen.sum())}
        if i is None:
            print(f"{fam}: no gait at or above {args.speed_mm_s:g} mm/s that did not fall")
            entry["chosen"] = None
            res["gaits"][fam] = entry
            continue
        g, s = x[i, :7], float(x[i, 7])
        cs, t = _sim(args.seconds)
        gs = np.stack([straight, straight, straight, g, g, g])
        ss = np.array([0.0, 1.0, -1.0, s, -s, 0.0], np.float32)
        m = measure(cs, t, fam, gs, ss, args.gain)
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
        res["gaits"][fam] = entry
        print(f"{fam}: chosen {','.join(f'{v:.3g}' for v in g)}; s {s:.3f}: "
              f"{obj[i, 0]:+.2f} deg/s at {obj[i, 1]:.1f} mm/s (radius "
              f"{radius_mm(obj[i, 0], obj[i, 1]):.0f} mm)")
        print("  run              turn_rate  yaw_slope  path_speed  velocity  vib_g  fallen")
        for n, row in check.items():
            print(f"  {n:15s} {row['turn_rate_deg_s']:+9.2f} {row['yaw_slope_deg_s']:+10.2f} "
                  f"{row['path_speed_mm_s']:11.1f} {row['velocity_mm_s']:9.1f} "
                  f"{row['vibration_g']:6.3f}  {row['fallen']}")
        print(f"  mirror: turning +s {left:+.2f}, -s {right:+.2f} deg/s, sum {left + right:+.2f} "
              f"(drift at s = 0: the straight gait {m['turn_rate_deg_s'][0]:+.2f}, the turning "
              f"genome {m['turn_rate_deg_s'][5]:+.2f})")
    res["wall_s"] = time.perf_counter() - t0
    from mjx_gait.app import safeio
    safeio.atomic_write(args.out, json.dumps(res, indent=1) + "\n")
    print(f"wrote {args.out}")
    return res


BLEND_US = (-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0)


def blend_profile(family, straight, turning, s_turn, seconds=6.0, us=BLEND_US, gain=0.5):
    """The blend's command held constant at each u of `us` (`turning.blend_command`: genome
    straight + |u| (turning - straight), steer u s_turn), one batch: {"u", "turn_rate_deg_s",
    "path_speed_mm_s", "fallen"} lists. The search scores u = +-1 only; the guidance also
    asks for everything between, which is only useful if the turn grows with u."""
    from mjx_gait.sim import turning as tl
    us = np.asarray(us, np.float32)
    p = {"genome": np.asarray(straight, np.float32), "turning": np.asarray(turning, np.float32),
         "s_turn": np.float32(s_turn)}
    cmds = [tl.blend_command(p, u) for u in us]
    cs, t = _sim(seconds)
    m = measure(cs, t, family, np.stack([np.asarray(c.genome) for c in cmds]),
                np.array([float(c.steer) for c in cmds], np.float32), gain)
    return {"u": us.tolist(), "turn_rate_deg_s": [round(float(v), 3) for v in
                                                   m["turn_rate_deg_s"]],
            "path_speed_mm_s": [round(float(v), 2) for v in m["path_speed_mm_s"]],
            "fallen": [bool(v) for v in m["fallen"]]}


def _pair_radius(m, i, j):
    """Radius (mm) of runs i (left) and j (right, mirrored) of `measure`: the mean |turn| at
    the mean path speed."""
    w = 0.5 * (m["turn_rate_deg_s"][i] - m["turn_rate_deg_s"][j])
    return _finite(radius_mm(w, 0.5 * (m["path_speed_mm_s"][i] + m["path_speed_mm_s"][j])))


def _finite(v):
    """float(v), None where it is not finite (JSON has no inf)."""
    v = float(v)
    return v if np.isfinite(v) else None


def radius_notes(path) -> list:
    """One line per family of a `steer turn` file whose turning gait does not turn tighter
    than its straight gait at s = +-1 (the blend then cannot follow corners better)."""
    notes = []
    for fam, e in json.loads(Path(path).read_text())["gaits"].items():
        a, b = e.get("turning_radius_mm"), e.get("straight_radius_mm")
        if a is not None and b is not None and not a < b:
            notes.append(f"note: {fam}: the turning gait's radius {a:.0f} mm is not below the "
                         f"straight gait's {b:.0f} mm at s = +-1: expect no better corners")
    return notes


def load_gaits(path) -> dict:
    """{family: (turning genome (7,), s, straight genome (7,))} of a `steer turn` file.

    Raises:
      ValueError: one line naming the file and what is wrong.
    """
    from mjx_gait.sim import genome
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--turning: {path}: no such file")
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"--turning: {path}: not a JSON file ({e})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"--turning: {path}: not a `steer turn` result (format {FORMAT!r})")
    out = {}
    try:
        straight = np.asarray(data["settings"]["straight"], np.float32)
        genome.check_feasible(straight)
        for fam, e in data["gaits"].items():
            if fam not in cli.GAITS:
                raise ValueError(f"unknown family {fam!r}")
            c = e.get("chosen")
            if c is None:
                continue
            g = np.asarray(c["genome"], np.float32)
            genome.check_feasible(g)
            s = float(c["steer"])
            if not 0 <= s <= 1:
                raise ValueError(f"{fam}: steer must be in [0, 1], got {s}")
            out[fam] = (g, s, straight)
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"--turning: {path}: {e}") from None
    if not out:
        raise ValueError(f"--turning: {path}: no family has a chosen turning gait")
    return out


def course_points(name, side_mm=2000.0):
    return steer.square(side_mm / 1e3) if name == "square" else COURSE


def corner_miss_mm(xy, path) -> list:
    """The COM track's (k, 2) m closest approach (mm) to each interior point of the path."""
    return [float(1e3 * np.min(np.linalg.norm(xy - q, axis=-1))) for q in path[1:-1]]


def follow(family, path, straight, turning, s_turn, seconds, kp=0.05, ki=0.005,
           radius_mm=500.0, lookahead_mm=300.0, gain=0.5, which=("before", "after"),
           keep_controls=False):
    """Before (the straight gait steered by the waypoint PI: `steer path`'s controller) and
    after (the blend of the straight and the turning gait by the same PI's u), each its own
    rollout of one robot (a batch's float order depends on its size, docs/gaits.md). Before is
    `BLEND_WAYPOINTS` with turning = straight and s_turn = 1, whose command is (straight, u)
    exactly: its samples equal `supervisors.WAYPOINTS`' bit for bit (checked once, 8 s).
    Returns ([result dicts], [COM tracks (k, 2) m]) in the order of `which`; with
    keep_controls also [(samples (K + 1, nsensordata), log of one robot, controls (num_steps,
    8))] for a replay (`clip`)."""
    from mjx_gait.sim import closedloop, supervisors as sv, turning as tl
    cs, t = _sim(seconds)
    g = np.asarray(straight, np.float32)[None]
    opts = closedloop.LoopOptions(gait=family, steer_gain=gain)
    res, tracks, kept = [], [], []
    for name in which:
        p = sv.waypoint_params(g, path, kp=kp, ki=ki, radius_m=radius_mm / 1e3,
                               lookahead_m=lookahead_mm / 1e3, sample_s=t.sample_period_s)
        p = tl.blend_params(p, g if name == "before" else np.asarray(turning, np.float32)[None],
                            1.0 if name == "before" else s_turn)
        t0 = time.perf_counter()
        out, log, *ctrl = cs.rollout(tl.BLEND_WAYPOINTS, opts, g, p,
                                     keep_controls=keep_controls)
        wall = time.perf_counter() - t0
        if keep_controls:
            kept.append((out[0], jax.tree.map(lambda a: np.asarray(a[0]), log), ctrl[0][0]))
        f, m = steer._measures(out, cs, t)
        xy = np.asarray(f["com"][0, :, :2])
        r, k = steer.path_measures(xy, np.asarray(log["sup"].index[0]), path, radius_mm,
                                   t.sample_period_s)
        u = np.abs(np.asarray(log["cmd_steer"][0, :k - 1]))
        # the waypoint supervisor takes the next segment once the COM's projection on the
        # current one passes (length - radius), wherever it is sideways: a robot that circles
        # wide can "finish" without passing a corner. So: the closest approach to each corner
        miss = corner_miss_mm(xy[:k], path)
        r["corner_miss_mm"] = miss
        r["completed"] = bool(r["time_s"] is not None and max(miss) <= radius_mm)
        res.append({"family": family, "controller": name, **r, "fallen": bool(m.fallen[0]),
                    "steer_saturated_share": float(np.mean(u >= (1.0 if name == "before"
                                                                 else s_turn) - 1e-6)),
                    "wall_s": wall})
        tracks.append(xy[:k])
    return (res, tracks, kept) if keep_controls else (res, tracks)


def clip(args, family, path, result, kept, seconds):
    """A clip (GIF / WebP / MP4) of one course run, replayed from the controls it applied
    (as `app/switchclip.py`): the run up to its end (or the whole run), with the segment, the
    commanded steer and the cross-track error on the frames. Returns a summary."""
    from mjx_gait.app import render as render_lib, trajectory, video
    cs, t = _sim(seconds)
    samples, log, ctrl = kept
    traj = trajectory.from_controls(cs.m, cs.host, ctrl)
    replayed = traj.samples()
    xy = traj.fields()["com"][t.num_pre::t.steps_per_sample, :2]
    ct = steer.cross_track_mm(xy, path)
    sp = t.sample_period_s

    def lines_at(t_gait):
        if t_gait < 0:
            return [f"{family}, {result['controller']}: settle"]
        k = min(len(log["cmd_steer"]) - 1, int(t_gait / sp + 1e-9))
        return [f"segment {int(log['sup'].index[k]) + 1}/{len(path) - 1}   steer "
                f"{float(log['cmd_steer'][k]):+.2f}   cross-track {ct[k]:4.0f} mm"]

    end = None if result["time_s"] is None else traj.gait_start_s + result["time_s"]
    renderer = render_lib.FrameRenderer(args.width, args.height, fast=True, m=traj.m)
    try:
        out = video.render_clip(traj, args.clip, renderer, fps=args.fps, seconds=end,
                                header=[f"{args.course}: {family}, {result['controller']}"],
                                lines_at=lines_at)
    finally:
        renderer.close()
    dur = traj.duration_s if end is None else min(end, traj.duration_s)
    return {"clip": str(out), "frames": int(np.floor(dur * args.fps + 1e-9)),
            "replay_equals_run": bool(np.array_equal(replayed, samples))}


def cmd_course(args):
    """``steer course``: before / after on the square or the waypoint course, per family."""
    from mjx_gait.sim import genome
    path = course_points(args.course, args.side_mm)
    if args.turning:
        gaits = load_gaits(args.turning)
    elif args.run != "before":
        raise ValueError("--turning: needed for --run after / both (a `steer turn` result)")
    else:
        gaits = {}
    fams = list(args.family) if args.family else (list(gaits) or ["crawl"])
    for fam in fams:
        if args.run != "before" and fam not in gaits:
            raise ValueError(f"--family: {fam} has no chosen turning gait in {args.turning} "
                             f"(it has: {', '.join(gaits) or 'none'})")
    if args.clip:
        from mjx_gait.app import render as render_lib, video
        if len(fams) != 1:
            raise ValueError(f"--clip: one family at a time (--family F), got {', '.join(fams)}")
        if args.width < 16 or args.height < 16:
            raise ValueError(f"--width/--height: at least 16 px, got {args.width}x{args.height}")
        video.check_output(args.clip, args.force)
        render_lib.select_gl()  # no offscreen OpenGL: a one-line error before the physics
    if args.turning:
        for line in radius_notes(args.turning):
            print(line)
    rows, plots = [], []
    for fam in fams:
        turning = gaits.get(fam)
        straight = turning[2] if turning else np.asarray(genome.parse_genome(cli.STEER_GENOME))
        which = ("before", "after") if args.run == "both" else (args.run,)
        prof = None
        if args.profile and turning:
            prof = blend_profile(fam, straight, turning[0], turning[1], gain=args.gain)
            print(f"{fam}: blend held at u = {', '.join(f'{u:+g}' for u in prof['u'])}: turn "
                  f"{', '.join(f'{v:+.2f}' for v in prof['turn_rate_deg_s'])} deg/s, path "
                  f"speed {', '.join(f'{v:.0f}' for v in prof['path_speed_mm_s'])} mm/s "
                  f"(6 s, constant)")
        res, tracks, *kept = follow(fam, path, straight, turning[0] if turning else None,
                                    turning[1] if turning else 1.0, args.seconds, args.kp,
                                    args.ki, args.radius_mm, args.lookahead_mm, args.gain,
                                    which, keep_controls=bool(args.clip))
        if args.clip:  # the last controller's run (after, with --run both)
            res[-1].update(clip(args, fam, path, res[-1], kept[0][-1], args.seconds))
        for r in res:
            r["course"] = args.course
            if prof is not None and r["controller"] == "after":
                r["blend_profile"] = prof
            print(json.dumps(r))
        rows += res
        plots.append((fam, res, tracks))
    if args.png:
        _plot(args.png, path, plots, args.course)
        print(f"wrote {args.png}")
    return rows


def _plot(png, path, plots, course):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mjx_gait.app import safeio
    fig = Figure(figsize=(4.6 * len(plots), 4.8))
    FigureCanvasAgg(fig)
    for j, (fam, res, tracks) in enumerate(plots):
        ax = fig.add_subplot(1, len(plots), j + 1)
        ax.plot(path[:, 0] * 1e3, path[:, 1] * 1e3, "k--", lw=1, label="path")
        ax.plot(*(path[1:].T * 1e3), "ko", ms=4)
        lines = [fam]
        for r, xy in zip(res, tracks):
            c = {"before": "C3", "after": "C0"}[r["controller"]]
            tt = "not reached" if r["time_s"] is None else f"{r['time_s']:.1f} s"
            if r["time_s"] is not None and not r["completed"]:
                tt += f" (a corner missed by {max(r['corner_miss_mm']):.0f} mm)"
            ax.plot(xy[:, 0] * 1e3, xy[:, 1] * 1e3, c, lw=1.3, label=r["controller"])
            lines.append(f"{r['controller']}: {r['cross_track_mean_mm']:.0f} / "
                         f"{r['cross_track_max_mm']:.0f} mm, {tt}")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title("\n".join(lines), fontsize=8)
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"{course}: COM track (cross-track mean / max, time)", fontsize=9)
    fig.tight_layout()
    with safeio.atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110)
