"""A run's result as one object: what :func:`mjx_gait.run.run` returns, and what
:func:`load_run` reads back from a finished run directory (as pymoo's ``minimize`` returns a
``Result``).

    import mjx_gait
    res = mjx_gait.load_run("runs/quick-20261217-053000")
    res.objectives            # (W, 3) vibration g, velocity mm/s, wsm mm: best over seeds
    res.to_records()[0]       # {"name": "T1", "w_a": ..., "vibration": ..., "A_FL": ...}
    res.to_arrays()["fx"]     # (W,)
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from mjx_gait.app import rundir
from mjx_gait.sim.genome import GENES
from mjx_gait.sim.objectives import OBJECTIVES


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A run's result.

    Attributes:
      run_dir: the run directory (every file of :mod:`mjx_gait.app.rundir`).
      names: W weight-vector names (T1..T19 for the paper's).
      weights: (W, 3) (w_a, w_v, w_wsm).
      genomes, objectives, fx: per weight vector, the best gait over seeds: (W, 7) genes
        (degrees x6, rad/s), (W, 3) (vibration g, velocity mm/s, wsm mm), (W,) f(x).
      genomes_per_seed, objectives_per_seed, fx_per_seed: the same per seed, leading axis S
        (None when a loaded run directory has no ``results_seeds.csv``).
      history: ``history.jsonl`` parsed, one dict per (generation, weight vector).
      hypervolume: ``hypervolume.json`` (:func:`mjx_gait.opt.hypervolume.summary`); {} if absent.
      carry: the final optimiser state (:class:`mjx_gait.opt.optimizer.Carry`); None when
        loaded (the state is in ``checkpoint.npz``; ``--resume`` reads it).
      config: the run's :class:`mjx_gait.config.Config` (None: no ``config.yaml``).
    """

    run_dir: Path
    names: list
    weights: np.ndarray
    genomes: np.ndarray
    objectives: np.ndarray
    fx: np.ndarray
    genomes_per_seed: np.ndarray | None
    objectives_per_seed: np.ndarray | None
    fx_per_seed: np.ndarray | None
    history: list
    hypervolume: dict
    carry: Any = None
    config: Any = None

    @property
    def rows(self) -> list[rundir.ResultRow]:
        """``results.csv``'s rows (:class:`mjx_gait.app.rundir.ResultRow`), with the config."""
        return rundir.load_results(self.run_dir)

    @property
    def paths(self) -> dict[str, Path]:
        """The files of the run directory that exist, by name (``"report.html"``, ...)."""
        return {p.relative_to(self.run_dir).as_posix(): p
                for p in sorted(Path(self.run_dir).rglob("*")) if p.is_file()}

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Columns of ``results.csv`` as arrays: ``name`` (W,) str, ``weights`` (W, 3),
        ``objectives`` (W, 3), ``fx`` (W,), ``genomes`` (W, 7), and one (W,) array per
        objective and gene (``vibration``, ..., ``A_FL``, ...)."""
        out = {"name": np.asarray(self.names), "weights": np.asarray(self.weights),
               "objectives": np.asarray(self.objectives), "fx": np.asarray(self.fx),
               "genomes": np.asarray(self.genomes)}
        out |= {k: out["objectives"][:, i] for i, k in enumerate(OBJECTIVES)}
        out |= {g: out["genomes"][:, i] for i, g in enumerate(GENES)}
        return out

    def to_records(self) -> list[dict]:
        """One dict per weight vector with ``results.csv``'s columns (floats), e.g. for
        ``pandas.DataFrame(res.to_records())``."""
        a = self.to_arrays()
        keys = ("w_a", "w_v", "w_wsm")
        return [{"name": str(n), **{k: float(a["weights"][i, j]) for j, k in enumerate(keys)},
                 **{k: float(a[k][i]) for k in OBJECTIVES}, "fx": float(a["fx"][i]),
                 **{g: float(a[g][i]) for g in GENES}} for i, n in enumerate(a["name"])]


def _seed_arrays(path: Path, names: list):
    """``results_seeds.csv`` (weight-vector major) -> (S, W, 7), (S, W, 3), (S, W)."""
    with open(path, newline="") as fh:
        recs = list(csv.DictReader(fh))
    w = len(names)
    if not recs or len(recs) % w:
        raise rundir.RunDirError(f"{path}: {len(recs)} rows, not a multiple of {w} weight "
                                 "vectors")
    s = len(recs) // w
    try:
        gen = np.array([[float(r[g]) for g in GENES] for r in recs], np.float32)
        obj = np.array([[float(r[k]) for k in OBJECTIVES] for r in recs])
        fx = np.array([float(r["fx"]) for r in recs])
    except (KeyError, TypeError, ValueError) as e:
        raise rundir.RunDirError(f"{path}: malformed row ({e})") from None
    return (gen.reshape(w, s, 7).swapaxes(0, 1), obj.reshape(w, s, 3).swapaxes(0, 1),
            fx.reshape(w, s).T)


def load_run(run_dir) -> RunResult:
    """Reads a finished run directory back: results.csv (best per weight vector),
    results_seeds.csv (per seed), history.jsonl, hypervolume.json and config.yaml.

    Raises:
      RunDirError: not a finished run directory, or a malformed file (one line naming it).
    """
    run_dir = Path(run_dir)
    rows = rundir.load_results(run_dir)
    names = [r.name for r in rows]
    per_seed = (None, None, None)
    if (run_dir / "results_seeds.csv").is_file():
        per_seed = _seed_arrays(run_dir / "results_seeds.csv", names)
    history = rundir.read_history(run_dir)
    hv_path = run_dir / "hypervolume.json"
    try:
        hv = json.loads(hv_path.read_text()) if hv_path.is_file() else {}
    except ValueError as e:
        raise rundir.RunDirError(f"{hv_path}: malformed JSON ({e})") from None
    return RunResult(
        run_dir=run_dir, names=names, weights=np.array([r.weights for r in rows]),
        genomes=np.array([r.genome for r in rows]),
        objectives=np.array([r.objectives for r in rows]), fx=np.array([r.fx for r in rows]), genomes_per_seed=per_seed[0],
        objectives_per_seed=per_seed[1], fx_per_seed=per_seed[2], history=history,
        hypervolume=hv, config=rows[0].config if rows else None)
