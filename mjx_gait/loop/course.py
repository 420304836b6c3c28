"""Path following before and after blending a straight and a turning gait
(`mjx-gait steer course`, docs/closed-loop.md, "Turning gaits"): the 2 m square or the
waypoint course (:data:`COURSE`), before (the straight gait with the waypoint PI steering,
`steer path`'s controller) and after (`loop/blend.py`'s `BLEND_WAYPOINTS`: the same PI's u
blends the straight and the turning gait of a `steer turn` file), each one robot's rollout;
cross-track error, time, corners, a top-view PNG and a clip replayed from the controls.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import jax
import numpy as np

from mjx_gait.loop import measures as ms
from mjx_gait.loop import simulator
from mjx_gait.loop.options import CourseOptions
from mjx_gait.loop.turning import FORMAT, measure
from mjx_gait.sim import gaits as gaits_lib


#: The waypoint course (m): turns left 60, right 120, left 90, left 120 degrees on 6.1 m.
COURSE = np.array([[0.0, 0.0], [1.2, 0.0], [1.8, 1.04], [2.55, -0.26], [3.59, 0.34],
                   [2.72, 0.84]], np.float32)



BLEND_US = (-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0)



def blend_profile(family, straight, turning, s_turn, seconds=6.0, us=BLEND_US, gain=0.5,
                  robot=None):
    """The blend's command held constant at each u of `us` (`blend.blend_command`: genome
    straight + |u| (turning - straight), steer u s_turn), one batch: {"u", "turn_rate_deg_s",
    "path_speed_mm_s", "fallen"} lists. The search scores u = +-1 only; the guidance also
    asks for everything between, which is only useful if the turn grows with u."""
    from mjx_gait.loop import blend as tl
    us = np.asarray(us, np.float32)
    p = {"genome": np.asarray(straight, np.float32), "turning": np.asarray(turning, np.float32),
         "s_turn": np.float32(s_turn)}
    cmds = [tl.blend_command(p, u) for u in us]
    cs, t = simulator.shared(seconds, robot)
    m = measure(cs, t, family, np.stack([np.asarray(c.genome) for c in cmds]),
                np.array([float(c.steer) for c in cmds], np.float32), gain)
    return {"u": us.tolist(), "turn_rate_deg_s": [round(float(v), 3) for v in
                                                   m["turn_rate_deg_s"]],
            "path_speed_mm_s": [round(float(v), 2) for v in m["path_speed_mm_s"]],
            "fallen": [bool(v) for v in m["fallen"]]}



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



def load_gaits(path, robot=None) -> dict:
    """{family: (turning genome (7,), s, straight genome (7,))} of a `steer turn` file, its
    genomes feasible on `robot` (a name or robot.yaml path; None or the ERS-7: the paper's
    genome space).

    Raises:
      ValueError: one line naming the file and what is wrong.
    """
    from mjx_gait.loop import turning
    space = turning.turn_space(robot).spec
    from mjx_gait.sim import genome
    check_feasible = genome.check_feasible if space is None else genome.space(space).check_feasible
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
        check_feasible(straight)
        for fam, e in data["gaits"].items():
            if fam not in gaits_lib.NAMES:
                raise ValueError(f"unknown family {fam!r}")
            c = e.get("chosen")
            if c is None:
                continue
            g = np.asarray(c["genome"], np.float32)
            check_feasible(g)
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
    return ms.square(side_mm / 1e3) if name == "square" else COURSE



def follow(family, path, straight, turning, s_turn, seconds, kp=0.05, ki=0.005,
           radius_mm=500.0, lookahead_mm=300.0, gain=0.5, which=("before", "after"),
           keep_controls=False, robot=None):
    """Before (the straight gait steered by the waypoint PI: `steer path`'s controller) and
    after (the blend of the straight and the turning gait by the same PI's u), each its own
    rollout of one robot (a batch's float order depends on its size, docs/gaits.md). Before is
    `BLEND_WAYPOINTS` with turning = straight and s_turn = 1, whose command is (straight, u)
    exactly: its samples equal `supervisors.WAYPOINTS`' bit for bit (checked once, 8 s).
    Returns ([result dicts], [COM tracks (k, 2) m]) in the order of `which`; with
    keep_controls also [(samples (K + 1, nsensordata), log of one robot, controls (num_steps,
    8))] for a replay (`clip`)."""
    from mjx_gait.loop import closedloop, supervisors as sv, blend as tl
    cs, t = simulator.shared(seconds, robot)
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
        f, m = simulator.measures(out, cs, t)
        xy = np.asarray(f["com"][0, :, :2])
        r, k = ms.path_measures(xy, np.asarray(log["sup"].index[0]), path, radius_mm,
                                   t.sample_period_s)
        u = np.abs(np.asarray(log["cmd_steer"][0, :k - 1]))
        # the waypoint supervisor takes the next segment once the COM's projection on the
        # current one passes (length - radius), wherever it is sideways: a robot that circles
        # wide can "finish" without passing a corner. So: the closest approach to each corner
        miss = ms.corner_miss_mm(xy[:k], path)
        r["corner_miss_mm"] = miss
        r["completed"] = bool(r["time_s"] is not None and max(miss) <= radius_mm)
        res.append({"family": family, "controller": name, **r, "fallen": bool(m.fallen[0]),
                    "steer_saturated_share": float(np.mean(u >= (1.0 if name == "before"
                                                                 else s_turn) - 1e-6)),
                    "wall_s": wall})
        tracks.append(xy[:k])
    return (res, tracks, kept) if keep_controls else (res, tracks)



def clip(opts: CourseOptions, family, path, result, kept, seconds):
    """A clip (GIF / WebP / MP4) of one course run, replayed from the controls it applied
    (as `loop/switchclip.py`): the run up to its end (or the whole run), with the segment, the
    commanded steer and the cross-track error on the frames. Returns a summary."""
    from mjx_gait.app import render as render_lib, trajectory, video
    cs, t = simulator.shared(seconds, opts.robot)
    samples, log, ctrl = kept
    traj = trajectory.from_controls(cs.m, cs.host, ctrl)
    replayed = traj.samples()
    xy = traj.fields()["com"][t.num_pre::t.steps_per_sample, :2]
    ct = ms.cross_track_mm(xy, path)
    sp = t.sample_period_s

    def lines_at(t_gait):
        if t_gait < 0:
            return [f"{family}, {result['controller']}: settle"]
        k = min(len(log["cmd_steer"]) - 1, int(t_gait / sp + 1e-9))
        return [f"segment {int(log['sup'].index[k]) + 1}/{len(path) - 1}   steer "
                f"{float(log['cmd_steer'][k]):+.2f}   cross-track {ct[k]:4.0f} mm"]

    end = None if result["time_s"] is None else traj.gait_start_s + result["time_s"]
    renderer = render_lib.FrameRenderer(opts.width, opts.height, fast=True, m=traj.m)
    try:
        out = video.render_clip(traj, opts.clip, renderer, fps=opts.fps, seconds=end,
                                header=[f"{opts.course}: {family}, {result['controller']}"],
                                lines_at=lines_at)
    finally:
        renderer.close()
    dur = traj.duration_s if end is None else min(end, traj.duration_s)
    return {"clip": str(out), "frames": int(np.floor(dur * opts.fps + 1e-9)),
            "replay_equals_run": bool(np.array_equal(replayed, samples))}



def study(opts: CourseOptions, log=print) -> list:
    """``steer course``: before / after on the square or the waypoint course, per family (one
    JSON line each printed); the rows."""
    from mjx_gait.loop import switching
    path = course_points(opts.course, opts.side_mm)
    if opts.turning:
        gaits = load_gaits(opts.turning, opts.robot)
    elif opts.run != "before":
        raise ValueError("--turning: needed for --run after / both (a `steer turn` result)")
    else:
        gaits = {}
    fams = list(opts.family) if opts.family else (list(gaits) or ["crawl"])
    for fam in fams:
        if opts.run != "before" and fam not in gaits:
            raise ValueError(f"--family: {fam} has no chosen turning gait in {opts.turning} "
                             f"(it has: {', '.join(gaits) or 'none'})")
    if opts.clip:
        from mjx_gait.app import render as render_lib, video
        if len(fams) != 1:
            raise ValueError(f"--clip: one family at a time (--family F), got {', '.join(fams)}")
        if opts.width < 16 or opts.height < 16:
            raise ValueError(f"--width/--height: at least 16 px, got {opts.width}x{opts.height}")
        video.check_output(opts.clip, opts.force)
        render_lib.select_gl()  # no offscreen OpenGL: a one-line error before the physics
    log(simulator.header(opts.robot))
    if opts.turning:
        for line in radius_notes(opts.turning):
            log(line)
    rows, plots = [], []
    for fam in fams:
        turning = gaits.get(fam)
        # without --turning: the robot's slow default gait (the ERS-7's STEER_GENOME)
        straight = turning[2] if turning else switching.default_gaits(opts.robot)[-1]
        which = ("before", "after") if opts.run == "both" else (opts.run,)
        prof = None
        if opts.profile and turning:
            prof = blend_profile(fam, straight, turning[0], turning[1], gain=opts.gain,
                                 robot=opts.robot)
            log(f"{fam}: blend held at u = {', '.join(f'{u:+g}' for u in prof['u'])}: turn "
                  f"{', '.join(f'{v:+.2f}' for v in prof['turn_rate_deg_s'])} deg/s, path "
                  f"speed {', '.join(f'{v:.0f}' for v in prof['path_speed_mm_s'])} mm/s "
                  f"(6 s, constant)")
        res, tracks, *kept = follow(fam, path, straight, turning[0] if turning else None,
                                    turning[1] if turning else 1.0, opts.seconds, opts.kp,
                                    opts.ki, opts.radius_mm, opts.lookahead_mm, opts.gain,
                                    which, keep_controls=bool(opts.clip), robot=opts.robot)
        if opts.clip:  # the last controller's run (after, with --run both)
            res[-1].update(clip(opts, fam, path, res[-1], kept[0][-1], opts.seconds))
        for r in res:
            r["course"] = opts.course
            if prof is not None and r["controller"] == "after":
                r["blend_profile"] = prof
            log(json.dumps(r))
        rows += res
        plots.append((fam, res, tracks))
    if opts.png:
        _plot(opts.png, path, plots, opts.course)
        log(f"wrote {opts.png}")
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
