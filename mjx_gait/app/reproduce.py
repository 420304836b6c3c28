"""A run's gait re-evaluated exactly as the run evaluated it: the run's numbers, to the bit.

A gait's float32 objectives depend on the compiled program that computed them and on the
gait's row in it (XLA's CPU code treats the last rows of a batch apart: on this project's CPU
the last 8 of 16 or 64). A run with `physics.chunk` (the default on a CPU, and always with the
MuJoCo C backend) evaluates every generation in chunks of `physics_chunk` gaits, each by one
jitted `evaluate_fn` (`parallel.ChunkedEvaluator`). So:

* :func:`locate` finds where a results.csv row was scored: the seed, the generation and the
  row in that generation's batch (the checkpoint's best objectives, found in
  ``evaluated.npz``);
* :func:`reevaluate` evaluates the genome by the same function, in a chunk of the same size,
  at the same row (the other rows copies of it: rows do not interact), in the same worlds (the
  generation's world key).

Runs evaluated as one program (`physics.chunk: null`, MJX/Warp on a GPU) cannot be reproduced
this way (the physics is compiled inside the generation step there); :func:`reevaluate`
refuses them.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import jax
import numpy as np

from mjx_gait import config as config_lib
from mjx_gait.app import rundir
from mjx_gait.sim.evaluate import make_evaluate_fn, make_timing
from mjx_gait.opt import optimizer
from mjx_gait.sim import parallel, worlds


@dataclasses.dataclass(frozen=True)
class Origin:
    """Where a run scored a results.csv row.

    Attributes:
      name: the weight vector's name (T2, ...).
      seed_index: s, the run (0..seeds-1; with G gaits 0..G seeds-1, gait-major) whose best
        the row is.
      gait: the index of its gait in ``cpg.gait`` (s // seeds).
      generation: g, the generation (0-based) that evaluated it.
      index: its row in generation g's flat batch (seeds x candidates).
      batch: that batch's size.
      chunk: gaits per physics chunk (run.json's ``physics_chunk``); None: one program.
      genome: (7,) float32 genes (degrees x6, rad/s).
      objectives: (3,) float32 as the run scored them (vibration g, velocity mm/s, wsm mm).
    """

    name: str
    seed_index: int
    gait: int
    generation: int
    index: int
    batch: int
    chunk: int | None
    genome: np.ndarray
    objectives: np.ndarray


def origins(run_dir, cfg: config_lib.Config | None = None) -> dict[str, Origin]:
    """Where the run in `run_dir` scored each of its results.csv rows, by name.

    Raises:
      RunDirError: not a finished run with its checkpoint, evaluated.npz and run.json, or a
        best that is not among the evaluated gaits.
    """
    run_dir = Path(run_dir)
    cfg = cfg or config_lib.load(run_dir / "config.yaml")
    carry, _ = rundir.load_checkpoint(run_dir, optimizer.init_carry(cfg), cfg)
    best = jax.tree.map(np.asarray, carry.best)
    found = rundir.read_evaluated(run_dir)
    if not found:
        raise rundir.RunDirError(f"{run_dir}: no evaluated.npz (needed to find where a gait "
                                 "was scored)")
    try:
        info = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError) as e:
        raise rundir.RunDirError(f"{run_dir / 'run.json'}: unreadable ({e})") from None
    if "physics_chunk" not in info:
        raise rundir.RunDirError(f"{run_dir / 'run.json'}: no physics_chunk (a run of an "
                                 "older mjx_gait)")
    obj = found[0]  # (G, S, M, 3)
    num_s, num_m = obj.shape[1:3]
    out = {}
    for w, name in enumerate(cfg.weight_names()):
        s = int(np.argmin(best.fitness[:, w]))  # as optimizer.best_over_seeds picks it
        hit = np.argwhere(np.all(obj[:, s] == best.objectives[s, w], axis=-1))
        if not len(hit):
            raise rundir.RunDirError(f"{run_dir}: {name}'s best objectives are not among the "
                                     "evaluated gaits of evaluated.npz")
        g, m = (int(v) for v in hit[0])
        out[name] = Origin(name=name, seed_index=s, gait=s // cfg.seeds, generation=g, index=s * num_m + m,
                           batch=num_s * num_m, chunk=info["physics_chunk"],
                           genome=best.genome[s, w].astype(np.float32),
                           objectives=best.objectives[s, w].astype(np.float32))
    return out


def locate(run_dir, name: str, cfg: config_lib.Config | None = None) -> Origin:
    """Where the run in `run_dir` scored its results.csv row `name` (see :func:`origins`).

    Raises:
      RunDirError: as :func:`origins`, or an unknown name.
    """
    found = origins(run_dir, cfg)
    if name not in found:
        raise rundir.RunDirError(f"{run_dir}: no result named {name!r} (known: "
                                 f"{', '.join(found)})")
    return found[name]


def layout(origin: Origin | None) -> tuple[int, int]:
    """(rows, row) of `origin`'s physics chunk, for :func:`mjx_gait.app.trajectory.simulate`;
    (1, 0) without an origin or chunks."""
    if origin is None or origin.chunk is None:
        return 1, 0
    size, _ = parallel.chunk_layout(origin.batch, origin.chunk)
    return size, origin.index % size


@functools.lru_cache(maxsize=2)
def _evaluate_fn(cfg: config_lib.Config, backend: str):
    """The run's jitted `evaluate_fn` and its params, built as `mjx_gait.run` builds them."""
    options = cfg.physics_options()
    timing = make_timing(cfg.eval.seconds, options)
    fn, params = make_evaluate_fn(timing, backend, options, cfg.physics.unroll,
                                  cfg.eval_options(), worlds=cfg.world_spec())
    return parallel.jit_evaluate(fn), params  # as the run's ChunkedEvaluator calls it


def reevaluate(cfg: config_lib.Config, origin: Origin, backend: str):
    """`origin`'s genome evaluated as the run did (same function, chunk size, row, worlds).

    Args:
      cfg: the run's config.
      origin: from :func:`locate`.
      backend: the run's resolved physics backend (run.json's ``backend``).

    Returns:
      (objectives (3,) float32, fallen bool): equal to the run's ``origin.objectives``.

    Raises:
      RunDirError: the run evaluated its physics as one program (``physics_chunk`` None).
    """
    if origin.chunk is None:
        raise rundir.RunDirError("the run evaluated its physics as one program "
                                 "(physics.chunk: null): its numbers cannot be reproduced "
                                 "outside it; replayed numbers agree to about 1e-5")
    spec = cfg.world_spec()
    fn, params = _evaluate_fn(cfg, backend)
    size, row = layout(origin)
    rows = origin.genome[None]
    if len(cfg.cpg.gaits()) > 1:  # gait-tagged, as optimizer.eval_rows
        rows = np.concatenate([rows, np.full((1, 1), origin.gait, rows.dtype)], axis=1)
    rows = np.broadcast_to(rows, (size, rows.shape[1])).copy()
    args = (params, rows)
    if spec.active:
        key = optimizer.generation_key(cfg, origin.generation)
        args += (worlds.world_key(cfg.seed, key, spec.resample),)
    res = fn(*args)
    return (np.asarray(res.objectives[row], np.float32),
            bool(np.asarray(res.details.fallen[row])))
