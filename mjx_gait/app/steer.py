"""Closed-loop demos and studies (MuJoCo C, `sim/chunked.py`): steering, path following, posture
feedback, gait switching, the cost of a chunk. ``mjx-gait steer DEMO`` (``python -m
mjx_gait.app.steer DEMO`` the same; the parser is `mjx_gait.cli.steer_parser`):

    mjx-gait steer yaw      [--genome G] [--steer=-1,-0.5,0,0.5,1] [--gain 0.5]
                            [--gait crawl|walk|trot|pace|bound]
    mjx-gait steer heading  [--genome G] [--heading-deg 45] [--kp 0.05] [--ki 0.005]
    mjx-gait steer path     [--genome G] [--side-mm 2000] [--kp 0.05] [--ki 0.005]
                            [--seconds 200] [--png runs/path.png]
    mjx-gait steer feedback [--genome G] [--roll-gains 0,0.25,0.5,1] [--pitch-gain 0]
                            [--paw-heights 0,0.5,1]
    mjx-gait steer switch   [--gaits G1;G2] [--worlds 64] [--roughness-mm 35]
                            [--up-deg 12] [--down-deg 3]
    mjx-gait steer switch-clip --out runs/switch.webp [--world 0] [the switch options]
                            [--fps 15] [--width 320] [--height 240]
    mjx-gait steer cost     [--n 32] [--seconds 4]
    mjx-gait steer turn     [--family crawl,walk,trot] [--speed-mm-s 50] [--population 16]
                            [--generations 10] [--seconds 6] [--out runs/turning.json]
    mjx-gait steer course   [--course square|waypoints] [--turning runs/turning.json]
                            [--run both|before|after] [--png runs/course.png]
                            (app/turning.py: turning gaits and the blend)

Units: yaw rate deg/s (positive = counter-clockwise seen from above = a left turn), speeds
mm/s, distances and cross-track error mm, times s, vibration g, WSM mm. Bad input: one line
and exit 2 (argparse's usage line before it), also for a missing offscreen OpenGL or ffmpeg
(switch-clip), before the physics; nothing is overwritten without --force.
"""

from __future__ import annotations

# ruff: noqa: E402
# (the module run as __main__ hands over to mjx_gait.cli before the imports below)
if __name__ == "__main__":  # python -m mjx_gait.app.steer: mjx_gait.cli parses (--help) first
    from mjx_gait.cli import module_main
    module_main("steer")

import json
import sys
import time
from pathlib import Path

import numpy as np

from mjx_gait import cli
from mjx_gait.sim import checks

#: The slow crawl that steers monotonically (docs/closed-loop.md), and the fast amble of
#: docs/fidelity.md (45, 40, 50, 5, -5, 15, 11). The parser is `mjx_gait.cli.steer_parser`.
STEER_GENOME = cli.STEER_GENOME
AMBLE_GENOME = cli.AMBLE_GENOME


# --- measures ---------------------------------------------------------------------------------
def yaw_rate_deg_s(quat, sample_s, skip=1 / 3):
    """Least-squares slope (deg/s) of the unwrapped yaw over the samples after the first
    `skip` share (the steering's transition): quat (..., K + 1, 4) -> (...)."""
    from mjx_gait.sim import closedloop
    yaw = np.unwrap(np.radians(np.asarray(closedloop.yaw_deg(quat))), axis=-1)
    t = np.arange(yaw.shape[-1]) * sample_s
    a = int(len(t) * skip)
    tc = t[a:] - t[a:].mean()
    slope = np.sum((yaw[..., a:] - yaw[..., a:].mean(-1, keepdims=True)) * tc, -1) / np.sum(tc * tc)
    return np.degrees(slope)


def cross_track_mm(xy, path):
    """Distance (mm) of each point xy (K, 2) m to the polyline path (M, 2) m: (K,)."""
    a, b = path[:-1][None], path[1:][None]
    p = xy[:, None]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0, 1)
    return 1e3 * np.min(np.linalg.norm(p - (a + t[..., None] * ab), axis=-1), -1)


def _sim(seconds, roughness_mm=0.0):
    from mjx_gait.sim import evaluate as ev
    from mjx_gait.sim import chunked, model
    options = model.PhysicsOptions(rough_floor_mm=roughness_mm)
    t = ev.make_timing(seconds, options)
    return chunked.ChunkedSim(t, options), t


def _measures(out, cs, t):
    from mjx_gait.sim import model, objectives
    f = model.split_sensordata(out, cs.slices)
    return f, objectives.compute(f, t.sample_period_s)


# --- subcommands ------------------------------------------------------------------------------
def cmd_yaw(args):
    from mjx_gait.sim import closedloop, supervisors as sv
    s = np.asarray(args.steer, np.float32)
    g = np.tile(args.genome[None], (len(s), 1))
    cs, t = _sim(args.seconds)
    out, _ = cs.rollout(sv.CONSTANT, closedloop.LoopOptions(steer_gain=args.gain, gait=args.gait),
                        g, sv.constant_params(g, s))
    f, m = _measures(out, cs, t)
    rate = yaw_rate_deg_s(f["torso_quat"], t.sample_period_s)
    rows = []
    print(f"genome {','.join(f'{v:g}' for v in args.genome)}, gait {args.gait}, gain {args.gain}, "
          f"{args.seconds:g} s")
    print("steer  yaw_rate_deg_s  velocity_mm_s  stance_slip_mm_s  fallen")
    for i in range(len(s)):
        row = {"gait": args.gait, "steer": float(s[i]), "yaw_rate_deg_s": float(rate[i]),
               "velocity_mm_s": float(m.velocity[i]), "stance_slip_mm_s": float(m.stance_slip[i]),
               "fallen": bool(m.fallen[i])}
        rows.append(row)
        print(f"{s[i]:+5.2f}  {rate[i]:+14.2f}  {float(m.velocity[i]):13.1f}  "
              f"{float(m.stance_slip[i]):16.1f}  {bool(m.fallen[i])}")
    return rows


def cmd_heading(args):
    from mjx_gait.sim import closedloop, supervisors as sv
    cs, t = _sim(args.seconds)
    g = args.genome[None]
    p = sv.heading_params(g, args.heading_deg, kp=args.kp, ki=args.ki, sample_s=t.sample_period_s)
    out, log = cs.rollout(sv.HEADING, closedloop.LoopOptions(steer_gain=args.gain), g, p)
    f, m = _measures(out, cs, t)
    yaw = np.asarray(closedloop.yaw_deg(f["torso_quat"][0]))
    from mjx_gait.sim.supervisors import wrap_deg
    err = np.abs(np.asarray(wrap_deg(args.heading_deg - yaw)))
    tt = np.arange(len(err)) * t.sample_period_s
    inside = np.nonzero(err <= args.band_deg)[0]
    settle = next((i for i in inside if np.all(err[i:] <= args.band_deg)), None)
    last = tt >= tt[-1] - 2.0
    res = {"heading_deg": args.heading_deg, "initial_error_deg": float(err[0]),
           "time_to_band_s": None if not len(inside) else float(tt[inside[0]]),
           "settled_s": None if settle is None else float(tt[settle]),
           "band_deg": args.band_deg, "final_error_mean_deg": float(err[last].mean()),
           "final_error_max_deg": float(err[last].max()), "fallen": bool(m.fallen[0])}
    print(json.dumps(res))
    return res


def square(side_m):
    """The demo path: a square of side `side_m` (m) from the origin along +x, turning left."""
    return np.array([[0, 0], [side_m, 0], [side_m, side_m], [0, side_m], [0, 0]], np.float32)


def path_measures(xy, index, path, radius_mm, sample_s):
    """How a run followed a polyline: ({"cross_track_mean_mm", "cross_track_max_mm",
    "time_s"}, k). xy (K + 1, 2) m, the COM at every sample; index (K,) the waypoint
    supervisor's segment after each sample's step; the end is reached at the first sample on
    the last segment within radius_mm of the path's last point (time_s None: never); the
    cross-track error (`cross_track_mm`) is taken over the k samples up to it."""
    ct = cross_track_mm(xy, path)
    end = np.linalg.norm(xy[1:] - path[-1], axis=-1) * 1e3  # samples 1..K
    last = np.asarray(index) == len(path) - 2  # on the last side
    reached = np.nonzero(last & (end < radius_mm))[0]
    t_end = float((reached[0] + 1) * sample_s) if len(reached) else None
    k = reached[0] + 2 if len(reached) else len(xy)
    return {"cross_track_mean_mm": float(ct[:k].mean()),
            "cross_track_max_mm": float(ct[:k].max()), "time_s": t_end}, int(k)


def cmd_path(args):
    from mjx_gait.sim import closedloop, supervisors as sv
    path = square(args.side_mm / 1e3)
    cs, t = _sim(args.seconds)
    g = args.genome[None]
    p = sv.waypoint_params(g, path, kp=args.kp, ki=args.ki, radius_m=args.radius_mm / 1e3,
                           lookahead_m=args.lookahead_mm / 1e3, sample_s=t.sample_period_s)
    t0 = time.perf_counter()
    out, log = cs.rollout(sv.WAYPOINTS, closedloop.LoopOptions(steer_gain=args.gain), g, p)
    wall = time.perf_counter() - t0
    f, m = _measures(out, cs, t)
    xy = np.asarray(f["com"][0, :, :2])
    followed, k = path_measures(xy, np.asarray(log["sup"].index[0]), path, args.radius_mm,
                                t.sample_period_s)
    res = {"side_mm": args.side_mm, **followed, "fallen": bool(m.fallen[0]), "wall_s": wall}
    print(json.dumps(res))
    if args.png:
        _plot_path(args.png, xy[:k], path, res, args.force)
        print(f"wrote {args.png}")
    return res


def _plot_path(png, xy, path, res, force):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mjx_gait.app import safeio
    fig = Figure(figsize=(5, 5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(path[:, 0] * 1e3, path[:, 1] * 1e3, "k--", lw=1, label="path")
    ax.plot(xy[:, 0] * 1e3, xy[:, 1] * 1e3, "C0", lw=1.5, label="COM")
    ax.plot(*(path[1:].T * 1e3), "ko", ms=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    tt = "not reached" if res["time_s"] is None else f"{res['time_s']:.1f} s"
    ax.set_title(f"cross-track mean {res['cross_track_mean_mm']:.0f} mm, "
                 f"max {res['cross_track_max_mm']:.0f} mm, {tt}", fontsize=9)
    ax.legend(loc="center", fontsize=8)
    with safeio.atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=120)


def cmd_feedback(args):
    from mjx_gait.sim import closedloop, supervisors as sv
    cs, t = _sim(args.seconds)
    g = args.genome[None]
    rows = []
    print("roll_gain pitch_gain paw_height  vib_g  v_mm_s  wsm_mm  paws4/3/2/<=1  roll_range_deg  "
          "fallen")
    for kr, ph in [(kr, ph) for ph in args.paw_heights for kr in args.roll_gains]:
        opts = closedloop.LoopOptions(roll_gain=kr, pitch_gain=args.pitch_gain, paw_height=ph)
        out, _ = cs.rollout(sv.CONSTANT, opts, g, sv.constant_params(g))
        _, m = _measures(out, cs, t)
        share = np.asarray(m.support_share[0])
        row = {"roll_gain": kr, "pitch_gain": args.pitch_gain, "paw_height": ph,
               "vibration_g": float(m.vibration[0]),
               "velocity_mm_s": float(m.velocity[0]), "wsm_mm": float(m.wsm[0]),
               "support_4_3_2_1": [round(float(v), 3) for v in share],
               "roll_range_deg": float(m.roll_range_deg[0]), "fallen": bool(m.fallen[0])}
        rows.append(row)
        print(f"{kr:9.2f} {args.pitch_gain:10.2f} {ph:10.2f}  {row['vibration_g']:.3f}  "
              f"{row['velocity_mm_s']:6.1f}  {row['wsm_mm']:6.1f}  {row['support_4_3_2_1']}  "
              f"{row['roll_range_deg']:6.1f}  {row['fallen']}")
    return rows


def cmd_cost(args):
    import jax

    from mjx_gait.sim import closedloop, genome, physics, supervisors as sv
    cs, t = _sim(args.seconds)
    g = np.asarray(genome.random_feasible(jax.random.PRNGKey(0), args.n))
    ctrl = np.asarray(jax.jit(lambda g: physics.controls(g, t, servo="webots"))(g))
    host = physics.MujocoSim(t)
    p = sv.constant_params(g)
    opts = closedloop.LoopOptions()
    host.rollout(ctrl)
    cs.rollout(sv.CONSTANT, opts, g, p)  # compile
    t_open, t_closed = [], []
    for _ in range(args.repeat):  # alternated, the best of each (the CPU is shared)
        t0 = time.perf_counter()
        ref = host.rollout(ctrl)
        t_open.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out, _ = cs.rollout(sv.CONSTANT, opts, g, p)
        t_closed.append(time.perf_counter() - t0)
    t_open, t_closed = min(t_open), min(t_closed)
    chunks = t.num_samples + 1
    res = {"n": args.n, "seconds": args.seconds, "chunks": chunks, "open_s": t_open,
           "closed_s": t_closed, "closed_physics_s": cs.physics_s, "ratio": t_closed / t_open,
           "per_chunk_ms": 1e3 * (t_closed - t_open) / chunks,
           "identical_samples": bool(np.array_equal(out, ref))}
    print(json.dumps(res))
    return res


def cmd_switch(args):
    from mjx_gait.app import switching
    return switching.study(args)


def cmd_switch_clip(args):
    from mjx_gait.app import switchclip
    return switchclip.clip(args)


def cmd_turn(args):
    from mjx_gait.app import turning
    return turning.cmd_turn(args)


def cmd_course(args):
    from mjx_gait.app import turning
    if args.turning:
        turning.load_gaits(args.turning)  # a bad file: one line, before any physics
    return turning.cmd_course(args)


def _check_out(path, force):
    if path and Path(path).exists() and not force:
        raise FileExistsError(f"{path}: exists (use --force to overwrite)")
    if path and not Path(path).parent.is_dir():
        raise FileNotFoundError(f"{path}: its directory does not exist")


def main(argv=None) -> int:
    """The command line; returns the exit status (2 for a user error)."""
    args = cli.steer_parser(prog="python -m mjx_gait.app.steer").parse_args(argv)
    try:
        gain = getattr(args, "gain", None)
        if gain is not None and not 0 <= gain <= 1:
            raise ValueError(f"--gain: must be in [0, 1], got {gain}")
        _check_out(args.json, args.force)
        _check_out(getattr(args, "png", None), args.force)
        if args.cmd == "turn":
            _check_out(args.out, args.force)
        res = {"yaw": cmd_yaw, "heading": cmd_heading, "path": cmd_path, "feedback": cmd_feedback,
               "cost": cmd_cost, "switch": cmd_switch, "switch-clip": cmd_switch_clip,
               "turn": cmd_turn, "course": cmd_course}[args.cmd](args)
    except (ValueError, FileExistsError, FileNotFoundError, checks.MissingDependency) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        from mjx_gait.app import safeio
        safeio.atomic_write(args.json, json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
