"""The one loop simulator every closed-loop study runs on, and the measures of its samples.

`make(seconds, options, backend)` is the simulator for a gait duration on a physics setting
(`model.PhysicsOptions`: the robot, whose model, sensors and fall rules the loop then has, a
rough floor's depth, the chest probe); `models` its per-world MuJoCo models (randomised
friction and floors, `worlds.mj_models`); `measures` the objectives of its samples with the
robot's own fall rules (`Robot.fall`) and mass (the cost of transport). A backend is a name of
the physics registry (`sim/backends.py`) with a closed loop of the studies' kind here
(:data:`LOOPS`): MuJoCo C's (`loop/chunked.py`: per-robot models, the controls kept for a
replay). MJX's closed loop is one scan (`loop/mjxloop.py`), a program of its own rather than
a host-side simulator, so the studies do not take it.
"""

from __future__ import annotations

import functools

#: Backend name (`sim/backends.REGISTRY`) -> the closed loop's simulator for it, "module:class"
#: of `mjx_gait/loop/`, made as ``cls(timing, options, nthread)``.
LOOPS = {"mujoco": "chunked:ChunkedSim"}


def make(seconds: float, options=None, backend: str = "mujoco", nthread: int | None = None):
    """(the loop simulator, `physics.Timing`) for `seconds` of gait on `options`
    (`model.PhysicsOptions`; None: the defaults) on `backend`.

    Raises:
      ValueError: a backend the registry lacks, or one without a closed loop of the studies.
    """
    import importlib

    from mjx_gait.sim import backends, model
    from mjx_gait.sim import evaluate as ev
    backends.get(backend)  # a name of the registry
    if backend not in LOOPS:
        raise ValueError(f"backend: the closed-loop studies run on {', '.join(LOOPS)}, got "
                         f"{backend!r} (MJX's closed loop: loop/mjxloop.py)")
    module, cls = LOOPS[backend].split(":")
    options = model.PhysicsOptions() if options is None else options
    t = ev.make_timing(seconds, options)
    sim = getattr(importlib.import_module(f"mjx_gait.loop.{module}"), cls)(t, options, nthread)
    return sim, t


@functools.lru_cache(maxsize=4)
def shared(seconds: float, robot: str | None = None):
    """One `make(seconds)` per duration and robot (`options_of`), kept (its compiled
    controllers are cached per supervisor): the studies that run many batches of one length."""
    return make(seconds, options_of(robot))


def options_of(robot: str | None = None, **kw):
    """`model.PhysicsOptions` on `robot` (a shipped robot's name or a robot.yaml path, as the
    studies' `--robot`; None: the default, the ERS-7) with the fields `kw`."""
    from mjx_gait.sim import model
    return model.PhysicsOptions(**kw) if robot is None else model.PhysicsOptions(robot=robot, **kw)


def reference_speed(robot: str | None = None) -> tuple:
    """(the robot's reference speed (mm/s), where it comes from): the velocity entry of its
    Tchebycheff reference point (`sim/reference.py`: robot.yaml's `reference:`, else the
    ERS-7's 150 mm/s Froude-scaled to its standing height, else the registry's)."""
    from mjx_gait.sim import options as sim_options
    from mjx_gait.sim import reference
    ref = reference.for_robot(options_of(robot), ("velocity",))
    return ref.point[0] / sim_options.specs(("velocity",))[0].sign, ref.sources[0]


def header(robot: str | None = None) -> str:
    """The studies' line naming the robot and its reference speed (`reference_speed`)."""
    from mjx_gait.sim import model
    r = model.robot_of(options_of(robot))
    v, source = reference_speed(robot)
    return (f"robot {r.name}: reference speed {v:g} mm/s ({source}; "
            f"{r.body_lengths_per_s(v):.2f} body lengths/s)")


def models(cs, worlds) -> list:
    """One `mujoco.MjModel` per world of `worlds` (`worlds.Worlds`) for the simulator `cs` (the
    entries its robot's trunk body names, `worlds.Targets`)."""
    from mjx_gait.sim import worlds as worlds_lib
    return worlds_lib.mj_models(cs.m, worlds, worlds_lib.Targets.of(cs.m, cs.robot.trunk_body))


def measures(out, cs, t):
    """(sensor fields, `objectives.Measures`) of samples `out` (N, K + 1, nsensordata) of the
    simulator `cs` at timing `t`: the robot's fall rules and mass (kg, every body)."""
    from mjx_gait.sim import model, objectives
    f = model.split_sensordata(out, cs.slices)
    return f, objectives.compute(f, t.sample_period_s, fall=cs.robot.fall,
                                 mass_kg=float(cs.m.body_subtreemass[0]))
