"""The report's gait clips: each weight vector's best gait re-simulated with MuJoCo C and
rendered into ``run_dir/videos``, and for a run over randomised worlds the same gait in the
worst world of its last generation."""

import re
import time

import jax
import numpy as np

from mjx_gait.app import reproduce, results, rundir

CLIP_SECONDS = 4.0
"""Default length (s of gait, after the settle) of the report's clips."""


def clip_filename(name, suffix):
    """A safe file name for a weight vector's clip: ``T2.gif``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) + suffix


def worst_world(res):
    """The trajectory of a robust run's best gait in the worst of the K worlds its generation
    last met (the final generation's draw, `eval.randomize`), by the run's f(x); with a caption.
    None for a nominal run. Returns (trajectory, the world in words, caption)."""
    from mjx_gait.app import trajectory
    from mjx_gait.opt import algorithm, optimizer
    from mjx_gait.sim import worlds

    cfg = res.config
    if cfg is None or not cfg.world_spec().active:
        return None
    spec = cfg.world_spec()
    key = worlds.world_key(cfg.seed, optimizer.generation_key(cfg, cfg.ga.generations - 1),
                           spec.resample)
    draw = jax.tree.map(np.asarray, worlds.draw(key, spec))
    fitness = optimizer.make_fitness(cfg)
    trajs = [trajectory.simulate(res.genome, res.seconds, res.timestep_ms, cfg, world=(draw, i))
             for i in range(spec.count)]
    objs = np.array([[float(t.objectives.vibration), float(t.objectives.velocity),
                      float(t.objectives.wsm)] for t in trajs])
    fell = np.array([bool(t.objectives.fallen) for t in trajs])
    fx = np.asarray(algorithm.effective_fitness(fitness(objs, np.asarray(res.weights, np.float32)),
                                         fell))
    i = int(np.argmax(fx))
    parts = [f"{name} {float(np.asarray(a)[i]):.2f}" for name, a in
             (("friction", draw.friction), ("trunk mass x", draw.mass_scale),
              ("servo x", draw.servo_scale)) if a is not None]
    if spec.roughness_mm > 0:
        parts.append(f"floor roughness {spec.roughness_mm:g} mm")
    world = ", ".join(parts)
    caption = (f"{res.name} in its worst of the {spec.count} worlds of the last generation "
               f"(world {i}: {world}): " + ("fallen; " if fell[i] else "")
               + f"vibration {objs[i, 0]:.3f} g, velocity {objs[i, 1]:.1f} mm/s, "
               f"WSM {objs[i, 2]:.1f} mm")
    return trajs[i], world, caption


def _origins(run_dir, cfg) -> dict:
    """Where the run scored each row (:func:`mjx_gait.app.reproduce.origins`), so that a clip
    gets the run's CPG targets; {} for a directory without a checkpoint (a synthetic one)."""
    if cfg is None:
        return {}
    try:
        return reproduce.origins(run_dir, cfg)
    except rundir.RunDirError:
        return {}


def render_clips(run_dir, rows, seconds, fps, width, height, suffix, log):
    """Renders each row's best gait into ``run_dir/videos`` and, for a run over randomised
    worlds, the same gait in its worst world; returns ({name: file}, {name: (file, caption)},
    notes)."""
    # MuJoCo rendering; imported only when videos are wanted
    from mjx_gait.app import render, trajectory, video as video_lib
    from mjx_gait.sim import model

    clips, worst, notes = {}, {}, []
    try:
        by_name = {r.name: r for r in results.load_results(run_dir)}
        if suffix == ".mp4" and video_lib.ffmpeg_exe() is None:
            raise render.ReplayError("MP4 needs ffmpeg (Debian: apt-get install ffmpeg, or "
                                     "pip install imageio-ffmpeg); use video_format='gif'")
        cfg = next((r.config for r in by_name.values() if r.config is not None), None)
        m = None if cfg is None else model.load(cfg.physics_options())  # the run's robot
        renderer = render.FrameRenderer(width, height, fast=True, m=m)
        where = _origins(run_dir, cfg)
    except render.ReplayError as e:
        print(f"report: no gait videos: {e}", file=log)
        return clips, worst, [f"Gait videos were not rendered: {e}"]
    videos = run_dir / "videos"
    videos.mkdir(exist_ok=True)
    t_start = t_first = time.perf_counter()
    print(f"report: rendering {len(rows)} clips ({seconds:g} s of gait each, {fps:g} fps, "
          f"{width}x{height})", file=log, flush=True)
    with renderer:
        for k, r in enumerate(rows):
            if k:  # i23: one progress line per clip; the ETA, from the second on, leaves out
                took = time.perf_counter() - t_start  # the first clip's one-off set-up (JAX)
                t_first = t_first if k > 1 else took
                eta = (f", ETA {(took - t_first) / (k - 1) * (len(rows) - k):.0f} s" if k > 1
                       else " (with the one-off set-up)")
                print(f"report: clip {k}/{len(rows)} done, {took:.0f} s{eta}", file=log,
                      flush=True)
            res = by_name.get(r["name"])
            if res is None or not np.all(np.isfinite(res.genome)):
                notes.append(f"{r['name']}: no genome, no clip")
                continue
            try:
                origin = where.get(res.name)
                traj = trajectory.simulate(res.genome, seconds, res.timestep_ms, res.config,
                                           layout=reproduce.layout(origin),
                                           gait=0 if origin is None else origin.gait)
                path = videos / clip_filename(res.name, suffix)
                video_lib.render_clip(
                    traj, path, renderer, fps, start_s=traj.gait_start_s, seconds=seconds,
                    header=video_lib.clip_header(res.name, res.weights, res.objectives))
                clips[res.name] = f"videos/{path.name}"
                found = worst_world(res)
                if found is not None:
                    wtraj, world, caption = found
                    wpath = videos / clip_filename(res.name + "_worst", suffix)
                    with render.FrameRenderer(width, height, fast=True, m=wtraj.m) as wr:
                        video_lib.render_clip(
                            wtraj, wpath, wr, fps, start_s=wtraj.gait_start_s, seconds=seconds,
                            header=[f"{res.name}: worst world", world])
                    worst[res.name] = (f"videos/{wpath.name}", caption)
            except Exception as e:  # noqa: BLE001 - one bad clip must not lose the report
                notes.append(f"{r['name']}: clip failed ({e})")
                print(f"report: {r['name']}: clip failed: {e}", file=log)
                continue
    return clips, worst, notes


