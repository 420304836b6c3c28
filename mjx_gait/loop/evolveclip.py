"""One run of an evolved supervisor (`mjx-gait steer evolve-clip`): a `steer evolve`
supervisor.json read back, simulated in one held-out changing-floor world, rendered as a clip
(the asked-for gait and the alarm on the frames) and seen from the side (floor profile, COM
height by gait, the alarm against its thresholds).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mjx_gait.loop.evolve import FLOOR_MM, TEST_SEED, Study
from mjx_gait.loop.options import EvolveClipOptions
from mjx_gait.sim import model


# --- one run of an evolved supervisor: a clip and a side view (`steer evolve-clip`) ----------
def load_supervisor(path) -> dict:
    """supervisor.json of `steer evolve`; ValueError / FileNotFoundError naming the file."""
    from mjx_gait.loop import policy
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--supervisor: {p}: not found (steer evolve writes it)")
    try:
        rec = json.loads(p.read_text())
        genes = np.asarray(rec["genes"], np.float32)
        pool = np.asarray(rec["pool"], np.float32)
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"--supervisor: {p}: not a supervisor.json ({e})") from None
    sizes = (len(policy.GENES), len(policy.GENES_RATE))
    if genes.shape not in [(n,) for n in sizes] or pool.ndim != 2 or pool.shape[1] != 7:
        raise ValueError(f"--supervisor: {p}: genes must be ({sizes[0]},) or ({sizes[1]},) and "
                         f"the pool (G, 7); got {genes.shape} and {pool.shape}")
    rec["genes"], rec["pool"] = genes, pool
    return rec



def simulate_one(rec: dict, world: int, count: int, seconds: float):
    """The evolved supervisor `rec` in test world `world` of `count`: (switchclip.SwitchRun
    whose index is the pool gait asked for and whose signal is the alarm, world info dict)."""
    from mjx_gait.app import trajectory
    from mjx_gait.loop import switchclip
    if not 0 <= world < count:
        raise ValueError(f"--world: must be in 0..{count - 1} (--test-worlds {count}), "
                         f"got {world}")
    families = tuple(rec.get("families", ("crawl",)))
    # the robot it was evolved on (a supervisor.json from before the option: the ERS-7)
    study = Study(seconds, probe=bool(rec.get("probe", True)), families=families,
                  robot=rec.get("robot"), combine=rec.get("combine", "sum"),
                  start_on=rec.get("start_on", "first"),
                  floor_sides_m=float(rec.get("floor_sides_m", 0.0)))
    models, info = study.models(TEST_SEED, count)
    m = models[world]
    sup, start, p = study.policy_params(rec["genes"][None], rec["pool"], rec.get(
        "pool_family", np.zeros(len(rec["pool"]), np.int32)))
    out, log, ctrl = study.sim.rollout(sup, study.opts, start, p, models=[m],
                                       keep_controls=True)
    calm = np.asarray(log["sup"].calm[0])
    index = np.where(calm == 1, int(p["calm_index"][0]), int(p["fast_index"][0]))
    traj = trajectory.from_controls(m, study.sim.host, ctrl[0])
    names = tuple(f"pool gait {i} ({families[f]})" for i, f in
                  enumerate(rec.get("pool_family", np.zeros(len(rec["pool"]), int))))
    run = switchclip.SwitchRun(traj=traj, samples=out[0], index=index,
                               tilt=np.asarray(log["sup"].alarm[0]), gaits=rec["pool"],
                               names=names, signal="alarm", unit="")
    one = {k: (v[world].item() if hasattr(v[world], "item") else v[world])
           for k, v in info.items()}
    return run, one



def side_view(png, run, world_info: dict, rec: dict, force=False):
    """The run seen from the side: the floor's profile under the robot's path (y = 0), the COM
    height coloured by the gait asked for, and the alarm against the thresholds."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from mjx_gait.app import safeio
    t = run.traj.timing
    com = run.traj.fields()["com"][t.num_pre::t.steps_per_sample]
    m = run.traj.m
    adr = int(m.hfield_adr[0])
    data = m.hfield_data[adr:adr + model.TERRAIN_NROW * model.TERRAIN_NCOL].reshape(
        model.TERRAIN_NROW, model.TERRAIN_NCOL)
    x = model.TERRAIN_X[0] + model.TERRAIN_CELL_M * np.arange(model.TERRAIN_NCOL)
    floor_mm = (data[model.TERRAIN_NROW // 2] - 1.0) * FLOOR_MM
    fig = Figure(figsize=(8, 5))
    FigureCanvasAgg(fig)
    a, b = fig.subplots(2, 1)
    keep = (x > com[:, 0].min() - 0.1) & (x < com[:, 0].max() + 0.2)
    a.fill_between(x[keep] * 1e3, floor_mm[keep], floor_mm[keep].min() - 10, color="0.8",
                   label=f"floor ({world_info['kind']}, edge {world_info['edge_m'] * 1e3:.0f} mm)")
    for g in np.unique(run.index):
        sel = np.concatenate([[run.index[0] == g], run.index == g])
        a.scatter(com[sel, 0] * 1e3, com[sel, 2] * 1e3 - 100, s=3, label=f"COM - 100 mm, "
                  f"{run.names[g]}")
    a.set_xlabel("x (mm)")
    a.set_ylabel("height (mm)")
    a.legend(fontsize=7)
    tt = (np.arange(len(run.tilt)) + 1) * t.sample_period_s
    up = rec["decoded"]["up"] if "decoded" in rec else float(rec["genes"][6])
    hyst = rec["decoded"]["hysteresis"] if "decoded" in rec else float(rec["genes"][7])
    b.plot(tt, run.tilt, lw=1, label="alarm")
    b.axhline(up, color="C3", lw=0.8, label="up")
    b.axhline(up * (1 - hyst), color="C2", lw=0.8, label="back")
    b.set_xlabel("gait time (s)")
    b.set_ylabel("alarm (scaled)")
    b.legend(fontsize=7)
    fig.tight_layout()
    with safeio.atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110)



def clip(opts: EvolveClipOptions, log=print) -> dict:
    """`steer evolve-clip`: the evolved supervisor in one test world, as a clip (and --png, a
    side view); prints and returns a summary."""
    from mjx_gait.app import render as render_lib, video
    from mjx_gait.loop import switchclip
    path = video.check_output(opts.out, opts.force)
    if opts.width < 16 or opts.height < 16:
        raise ValueError(f"--width/--height: at least 16 px, got {opts.width}x{opts.height}")
    rec = load_supervisor(opts.supervisor)
    render_lib.select_gl()  # no offscreen OpenGL: one line before the physics
    run, info = simulate_one(rec, opts.world, opts.test_worlds, opts.seconds)
    same = bool(np.array_equal(switchclip.replayed_samples(run), run.samples))
    lines = [f"test world {opts.world}/{opts.test_worlds}: {info['kind']} from x "
             f"{info['edge_m']:.2f} m", "evolved supervisor (steer evolve)"]
    switchclip.render(opts, run, path, lines=lines)
    if opts.png:
        side_view(opts.png, run, info, rec, opts.force)
    o = run.traj.objectives
    res = {"out": str(path), "world": opts.world, "kind": str(info["kind"]),
           "edge_m": float(info["edge_m"]), "replay_equals_run": same,
           "switches": [{"t_s": t, "from": a, "to": b} for t, a, b in run.switches()],
           "fallen": bool(o.fallen), "distance_mm": float(o.velocity) * opts.seconds,
           "vibration_g": float(o.vibration)}
    log(res)
    return res
