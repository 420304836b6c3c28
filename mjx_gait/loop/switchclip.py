"""A clip of a gait switch (`python -m mjx_gait.steer switch-clip --out FILE`).

One run of the switching study (`loop/switching.py`): world `--world` of the study's
`--worlds` randomised flat-then-rough floors, the `supervisors.SWITCHER` closed loop on
MuJoCo C in chunks (`loop/chunked.py`), which keeps the controls it applied. Those controls,
rolled out again from the same initial state in one `mujoco.rollout` call
(`trajectory.from_controls`), give every physics state of the run (the chunked run keeps only
the 30 ms samples), and the replayed samples are the chunked run's bit for bit
(tests/test_switchclip.py). The frames (`app/render.py`, the replays' renderer) carry a line
saying which gait the switcher has asked for, the filtered tilt it decides on, and when it
switched.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjx_gait.app import trajectory
from mjx_gait.loop import switching
from mjx_gait.loop.options import SwitchClipOptions

#: Names of `switching.DEFAULT_GAITS` for the overlay.
DEFAULT_NAMES = ("fast amble", "slow crawl")


@dataclasses.dataclass(frozen=True)
class SwitchRun:
    """One switcher run.

    Attributes:
      traj: every physics state (`trajectory.Trajectory`), replayed from the controls.
      samples: (K + 1, nsensordata) float32, the chunked run's samples.
      index: (K,) int, the gait the switcher asked for in sample period k (from the sample at
        the period's start, gait time k * sample_period_s).
      tilt: (K,) degrees, the filtered tilt it decided on.
      gaits: (G, 7) the gaits; names: (G,) their labels.
      signal, unit: what `tilt` is, for the overlay (the evolved supervisor's is its alarm).
    """

    traj: trajectory.Trajectory
    samples: np.ndarray
    index: np.ndarray
    tilt: np.ndarray
    gaits: np.ndarray
    names: tuple
    signal: str = "filtered tilt"
    unit: str = "deg"

    def switches(self) -> list:
        """[(gait time s, from, to)] of every change of the asked-for gait."""
        sp = self.traj.timing.sample_period_s
        k = np.nonzero(np.diff(self.index) != 0)[0] + 1
        return [(float(i * sp), int(self.index[i - 1]), int(self.index[i])) for i in k]

    def lines_at(self, t_gait: float) -> list:
        """The overlay's lines at gait time t_gait (s): the gait asked for, the filtered tilt,
        the switches so far."""
        sp = self.traj.timing.sample_period_s
        if t_gait < 0:
            i, tilt = 0, None
        else:
            k = min(len(self.index) - 1, int(t_gait / sp + 1e-9))
            i, tilt = int(self.index[k]), float(self.tilt[k])
        first = f"gait {i}: {self.names[i]}"
        if tilt is not None:
            first += f"   {self.signal} {tilt:4.1f}" + (f" {self.unit}" if self.unit else "")
        done = [s for s in self.switches() if s[0] <= t_gait]
        second = ("switched " + ", ".join(f"{a}->{b} at {t:.2f} s" for t, a, b in done)
                  if done else "no switch yet")
        return [first, second]


def simulate(opts: SwitchClipOptions) -> SwitchRun:
    """The switcher's run in world opts.world of the study's worlds (`switching.setup`'s
    opts, and opts.gaits, up_deg, down_deg, filter_s, dwell_s)."""
    from mjx_gait.loop import supervisors as sv

    gaits = switching.check_gaits(opts.gaits, opts.robot)
    if not 0 <= opts.world < opts.worlds:
        raise ValueError(f"--world: must be in 0..{opts.worlds - 1} (--worlds {opts.worlds}), "
                         f"got {opts.world}")
    if not opts.up_deg > opts.down_deg:
        raise ValueError(f"--up-deg ({opts.up_deg:g}) must be above --down-deg "
                         f"({opts.down_deg:g})")
    ers7 = np.array_equal(gaits, np.asarray(switching.DEFAULT_GAITS, np.float32))
    names = DEFAULT_NAMES if ers7 else tuple(
        ",".join(f"{v:g}" for v in g) for g in gaits)
    cs, t, models, loop = switching.setup(opts)
    m = models[opts.world]
    p = sv.switcher_params(1, gaits, up_deg=opts.up_deg, down_deg=opts.down_deg,
                           tau_s=opts.filter_s, dwell_s=opts.dwell_s, sample_s=t.sample_period_s)
    out, log, ctrl = cs.rollout(sv.SWITCHER, loop, gaits[:1], p, models=[m], keep_controls=True)
    traj = trajectory.from_controls(m, cs.host, ctrl[0])
    return SwitchRun(traj=traj, samples=out[0], index=np.asarray(log["sup"].index[0]),
                     tilt=np.asarray(log["sup"].tilt[0]), gaits=gaits, names=names)


def header(opts, run: SwitchRun) -> list:
    """The clip's first lines: the world and the rule."""
    return [f"world {opts.world}/{opts.worlds}: {opts.roughness_mm:g} mm rough from x "
            f"{switching.FLAT_UNTIL_M:g} m",
            f"switch up: tilt ({opts.filter_s:g} s filter) > {opts.up_deg:g} deg"]


def render(opts, run: SwitchRun, path, renderer=None, lines=None):
    """Writes the clip of `run` to `path` (GIF / WebP / MP4, `app/video.py`): the whole run
    (settle and gait) at opts.fps, frames opts.width x opts.height. Returns the path."""
    from mjx_gait.app import render as render_lib, video

    own = renderer is None
    if own:
        renderer = render_lib.FrameRenderer(opts.width, opts.height, fast=True, m=run.traj.m)
    try:
        return video.render_clip(run.traj, path, renderer, fps=opts.fps,
                                 header=header(opts, run) if lines is None else lines,
                                 lines_at=run.lines_at)
    finally:
        if own:
            renderer.close()


def replayed_samples(run: SwitchRun) -> np.ndarray:
    """The replay's rows at the chunked run's samples, (K + 1, nsensordata) float32."""
    return run.traj.samples()


def clip(opts: SwitchClipOptions, log=print) -> dict:
    """`steer switch-clip`: simulates, checks the replay against the run, renders; returns and
    prints a summary (frames, switches with the COM's x there, objectives)."""
    from mjx_gait.app import render as render_lib, video

    path = video.check_output(opts.out, opts.force)
    if opts.width < 16 or opts.height < 16:
        raise ValueError(f"--width/--height: at least 16 px, got {opts.width}x{opts.height}")
    render_lib.select_gl()  # no offscreen OpenGL: a one-line error before the physics
    run = simulate(opts)
    same = bool(np.array_equal(replayed_samples(run), run.samples))
    render(opts, run, path)
    com_x = run.traj.fields()["com"][run.traj.timing.num_pre::run.traj.timing.steps_per_sample, 0]
    sp = run.traj.timing.sample_period_s
    o = run.traj.objectives
    res = {"out": str(path), "frames": int(np.floor(run.traj.duration_s * opts.fps + 1e-9)),
           "fps": opts.fps, "world": opts.world, "replay_equals_run": same,
           "switches": [{"t_s": t, "from": a, "to": b, "com_x_m": float(com_x[round(t / sp)])}
                        for t, a, b in run.switches()],
           "fallen": bool(o.fallen), "velocity_mm_s": float(o.velocity),
           "vibration_g": float(o.vibration), "wsm_mm": float(o.wsm)}
    log(res)
    return res
