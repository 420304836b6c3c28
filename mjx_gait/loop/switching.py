"""Gait switching by sensing, on a floor that turns rough (`python -m mjx_gait.steer switch`).

K randomised worlds (`sim/worlds.py`: paw-floor friction uniform in FRICTION, a rough height
field of `--roughness-mm`): the floor is flat (z = 0) for x < FLAT_UNTIL_M and rough beyond,
so a robot walking +x meets the change after a few seconds. In every world: each given gait
alone (a constant supervisor) and `supervisors.SWITCHER`, which starts on the first gait and
moves to the next when the filtered body tilt passes `--up-deg`, back below `--down-deg`.
Reported per controller (means over the worlds): forward distance (mm, COM displacement along
+x), falls (count), vibration (g) and WSM (mm) over the worlds it did not fall in, and for the
switcher the share of samples on each gait, the switches per run, the runs that switched and
those whose first switch came while still on the flat part (a false alarm). On any robot
(`--robot`, default the ERS-7): its model, fall rules, senses and default gaits
(`default_gaits`); the header names it and its reference speed (`simulator.header`).
"""

from __future__ import annotations

import jax
import numpy as np

from mjx_gait.loop import simulator
from mjx_gait.loop.options import SwitchOptions
from mjx_gait.sim import model

FLAT_UNTIL_M = 0.5
FRICTION = (0.6, 1.0)
#: Fastest first: the fast amble of docs/fidelity.md, then the slow crawl that steers.
DEFAULT_GAITS = ((45, 40, 50, 5, -5, 15, 11), (30, 30, 40, 10, -5, 10, 8))


def flat_then_rough(terrain: np.ndarray) -> np.ndarray:
    """Heights (K, nrow * ncol) in [0, 1] with the columns at x < FLAT_UNTIL_M set flat (1)."""
    x = model.TERRAIN_X[0] + model.TERRAIN_CELL_M * np.arange(model.TERRAIN_NCOL)
    t = np.array(terrain, np.float64).reshape(-1, model.TERRAIN_NROW, model.TERRAIN_NCOL)
    t[:, :, x < FLAT_UNTIL_M] = 1.0
    return t.reshape(len(t), -1)


def summary(name, m, seconds, extra=None):
    ok = ~np.asarray(m.fallen)
    dist = np.asarray(m.velocity) * seconds
    row = {"controller": name, "distance_mm": float(dist.mean()),
           "falls": int((~ok).sum()), "worlds": int(len(ok)),
           "vibration_g": float(np.asarray(m.vibration)[ok].mean()) if ok.any() else None,
           "wsm_mm": float(np.asarray(m.wsm)[ok].mean()) if ok.any() else None}
    row.update(extra or {})
    return row


#: The derived default gaits of a robot without robot.yaml `loop_gaits:` (`default_gaits`):
#: (amplitude share of its upper bound, w_sw share of its window) of the fast and the slow
#: gait; both swing about the robot's stand (offsets the stand's hips, knees its knees).
DERIVED_SHARES = {"fast": (0.5, 0.7), "slow": (0.35, 0.45)}


def default_gaits(robot=None) -> np.ndarray:
    """A robot's default closed-loop gaits (G >= 2, 7) float32, fastest first: its robot.yaml's
    `loop_gaits:` (the ERS-7's: exactly DEFAULT_GAITS), else two derived from its gene window
    (`Robot.genome`, `sim/robotgenome.py`) and stand (`Robot.stand_deg`): offsets and knees
    at the stand, the amplitudes and w_sw at `DERIVED_SHARES`, repaired into the robot's
    feasible set. `robot`: a `sim.robot.Robot`, a name or robot.yaml path, or None (the
    default robot)."""
    from mjx_gait.sim import robot as robot_lib
    if not isinstance(robot, robot_lib.Robot):
        robot = model.robot_of(model.PhysicsOptions() if robot is None
                               else model.PhysicsOptions(robot=robot))
    if robot.loop_gaits:
        return np.asarray(robot.loop_gaits, np.float32)
    from mjx_gait.sim import genome as genome_lib
    lo, hi = robot.genome.lower_array, robot.genome.upper_array
    (hip_f, knee_f), (hip_h, knee_h) = robot.stand_deg
    rows = []
    for a, w in DERIVED_SHARES.values():
        rows.append([a * hi[0], a * hi[1], knee_f, knee_h, hip_f, hip_h,
                     lo[6] + w * (hi[6] - lo[6])])
    sp = genome_lib.space(robot.genome)
    return np.asarray(sp.repair(sp.clip(np.asarray(rows, np.float32))), np.float32)


def check_gaits(gaits, robot=None) -> np.ndarray:
    """The study's gaits (G >= 2, 7) float32 (None: the robot's `default_gaits`, for the ERS-7
    DEFAULT_GAITS); ValueError naming --gaits."""
    gaits = np.asarray(default_gaits(robot) if gaits is None else gaits, np.float32)
    if len(gaits) < 2:
        raise ValueError("--gaits: give at least two gaits separated by ';' (fastest first)")
    return gaits


def draw_worlds(count: int, roughness_mm: float, seed: int, robot: str | None = None):
    """The study's K flat-then-rough worlds (`worlds.Worlds`, friction in FRICTION) and the
    physics options their floor needs (its rough_floor_mm), on `robot` (None: the default)."""
    from mjx_gait.sim import worlds as worlds_lib
    spec = worlds_lib.WorldSpec(count=count, friction=FRICTION, roughness_mm=roughness_mm)
    w = worlds_lib.draw(jax.random.key(seed), spec)
    return (w._replace(terrain=flat_then_rough(np.asarray(w.terrain))),
            spec.physics_options(simulator.options_of(robot)))


def setup(opts: SwitchOptions, probe: bool = False):
    """The study's worlds and simulator: (the loop simulator, timing, K MjModels, LoopOptions)
    from opts.worlds (K), opts.roughness_mm, opts.seed, opts.seconds, opts.tau_s and
    opts.noise (the robot's real senses x noise, keyed by opts.seed; 0: ideal), on opts.robot
    (its model, fall rules, senses; the loop binds it: `closedloop.bind_robot`); `probe`:
    with the chest distance probe (`model.PhysicsOptions.probe`, sensors only)."""
    import dataclasses

    from mjx_gait.loop import closedloop

    from mjx_gait.loop import senses

    w, options = draw_worlds(opts.worlds, opts.roughness_mm, opts.seed, opts.robot)
    cs, t = simulator.make(opts.seconds, dataclasses.replace(options, probe=probe))
    noise = getattr(opts, "noise", 0.0)  # real senses (docs/closed-loop.md#real-senses)
    loop = closedloop.LoopOptions(tau_s=opts.tau_s,
                                  senses=senses.for_robot(cs.robot, noise, opts.seed))
    return cs, t, simulator.models(cs, w), loop


def study(opts: SwitchOptions, log=print) -> list:
    """Runs the study; returns the table's rows (dicts) and prints them."""
    from mjx_gait.loop import supervisors as sv

    robot = opts.robot
    gaits = check_gaits(opts.gaits, robot)
    k = opts.worlds
    cs, t, models, loop = setup(opts)

    def measures(out):
        return simulator.measures(out, cs, t)[1]

    g = np.repeat(gaits, k, axis=0)  # row i * k + j: gait i in world j
    out, _ = cs.rollout(sv.CONSTANT, loop, g, sv.constant_params(g), models=models * len(gaits))
    m_single = measures(out)
    rows = []
    for i in range(len(gaits)):
        part = jax.tree.map(lambda a: np.asarray(a)[i * k:(i + 1) * k], m_single)
        rows.append(summary(f"gait {i} alone", part, opts.seconds))
    p = sv.switcher_params(k, gaits, up_deg=opts.up_deg, down_deg=opts.down_deg,
                           tau_s=opts.filter_s, dwell_s=opts.dwell_s,
                           sample_s=t.sample_period_s)
    out, trace = cs.rollout(sv.SWITCHER, loop, np.repeat(gaits[:1], k, 0), p, models=models)
    idx = np.asarray(trace["sup"].index)  # (k, K)
    share = {f"share_gait_{i}": float((idx == i).mean()) for i in range(len(gaits))}
    share["switches_per_run"] = float((np.diff(idx, axis=1) != 0).sum(1).mean())
    x = out[:, 1:, slice(*cs.slices["com"])][..., 0]  # COM x after each period (m)
    switched = idx > 0
    first = np.argmax(switched, axis=1)
    share["switched_runs"] = int(switched.any(1).sum())
    share["first_switch_on_flat"] = int(np.sum(switched.any(1)
                                               & (x[np.arange(k), first] < FLAT_UNTIL_M)))
    rows.append(summary("switcher", measures(out), opts.seconds, share))
    log(simulator.header(robot) + "; gaits " + "; ".join(
        ",".join(f"{v:g}" for v in g) for g in gaits))
    log(f"{k} worlds, friction {FRICTION}, flat until x = {FLAT_UNTIL_M} m then "
          f"{opts.roughness_mm:g} mm rough; {opts.seconds:g} s; switch up {opts.up_deg} deg, "
          f"down {opts.down_deg} deg" + (f"; real senses, noise x {opts.noise:g}"
                                            if getattr(opts, "noise", 0.0) else ""))
    for r in rows:
        log(r)
    return rows
