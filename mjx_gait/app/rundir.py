"""The run directory: every file a run writes and reads, in one place.

A run directory holds (all written by :func:`mjx_gait.run.run`):

* ``config.yaml`` -- the resolved config (:func:`write_config`); ``run.json`` -- backend,
  device, versions, model variant (:func:`write_run_info`);
* ``history.jsonl`` -- one JSON line per (generation, weight vector): best and mean f(x) (keys
  ``best_f``, ``mean_f``), the best objectives, fallen share, seconds (:func:`append_history`,
  :func:`read_history`);
* ``checkpoint.npz`` -- the optimiser state after the last finished generation, written
  atomically (:func:`save_checkpoint`, :func:`load_checkpoint`); ``evaluated.npz`` -- every gait
  evaluated: objectives (G, S, M, 3), fallen (G, S, M) (:func:`save_evaluated`);
* ``results.csv`` -- the best gait per weight vector (:data:`RESULTS_HEADER`, the one reader:
  :func:`load_results`); ``results_seeds.csv`` -- per (weight vector, seed);
  ``hypervolume.json``;
* ``results.md``, figures and ``report.html`` -- built by :mod:`mjx_gait.app.report` and
  :mod:`mjx_gait.app.figures`.

Units: objectives (vibration g, velocity mm/s, wsm mm); genomes degrees x6 and rad/s.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import json
import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import config as config_lib
from mjx_gait.sim.genome import GENES
from mjx_gait.sim.objectives import OBJECTIVES

RESULTS_HEADER = ("name", "w_a", "w_v", "w_wsm", *OBJECTIVES, "fx", *GENES)
"""Columns of ``results.csv``."""

#: Extra ``results.csv`` columns of a run over randomised worlds (``eval.randomize``): the
#: best gait's std over its worlds, its worst world's value (max vibration, min velocity,
#: min WSM) and the share of its worlds in which it fell; the objectives columns then hold
#: the aggregate (``eval.aggregate``).
SPREAD_HEADER = (*(f"{k}_std" for k in OBJECTIVES), *(f"{k}_worst" for k in OBJECTIVES),
                 "fall_rate")

SEED_RESULTS_HEADER = ("name", "seed", "w_a", "w_v", "w_wsm", *OBJECTIVES, "fx", *GENES)
"""Columns of ``results_seeds.csv``."""


class RunDirError(config_lib.ConfigError):
    """A run directory (or one of its files) a user must fix; ``str(e)`` is one line."""


def default_out(name: str) -> Path:
    """``runs/<name>-<timestamp>`` (with a suffix if it exists)."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path("runs") / f"{name}-{stamp}"
    i = 1
    while out.exists():
        i += 1
        out = Path("runs") / f"{name}-{stamp}-{i}"
    return out


def write_config(run_dir: Path, cfg: config_lib.Config) -> None:
    (Path(run_dir) / "config.yaml").write_text(config_lib.dump(cfg))


def write_run_info(run_dir: Path, info: dict) -> None:
    """``run.json``: what ran where (backend, device, versions, model variant)."""
    (Path(run_dir) / "run.json").write_text(json.dumps(info, indent=2) + "\n")


def start_history(run_dir: Path) -> None:
    (Path(run_dir) / "history.jsonl").write_text("")


def append_history(run_dir: Path, records: list[dict]) -> None:
    with open(Path(run_dir) / "history.jsonl", "a") as fh:
        fh.writelines(json.dumps(r) + "\n" for r in records)


def read_history(run_dir: Path) -> list[dict]:
    path = Path(run_dir) / "history.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def truncate_history(run_dir: Path, generations: int) -> None:
    """Drops history lines at or past `generations` (a kill between checkpoint and history)."""
    path = Path(run_dir) / "history.jsonl"
    if path.exists():
        keep = [ln for ln in path.read_text().splitlines()
                if ln and json.loads(ln)["generation"] < generations]
        path.write_text("".join(ln + "\n" for ln in keep))


def write_hypervolume(run_dir: Path, hv: dict) -> None:
    (Path(run_dir) / "hypervolume.json").write_text(json.dumps(hv, indent=2) + "\n")


# --- checkpoints and every evaluated gait ------------------------------------------------------

def save_checkpoint(run_dir: Path, carry, generations_done: int) -> None:
    """``checkpoint.npz``: the leaves of the optimiser state (a pytree of arrays) and how many
    generations are done. Atomic: a temp file in the run directory, renamed over the old one."""
    leaves = jax.tree.leaves(carry)
    arrays = {f"a{i}": np.asarray(x) for i, x in enumerate(leaves)}
    tmp = run_dir / "checkpoint.tmp.npz"
    with open(tmp, "wb") as fh:
        np.savez(fh, generations_done=generations_done, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, run_dir / "checkpoint.npz")


def load_checkpoint(run_dir: Path, template):
    """(state shaped like `template`, generations done) from `checkpoint.npz`.

    Raises:
      RunDirError: the checkpoint does not match the config (other sizes or algorithm).
    """
    with np.load(run_dir / "checkpoint.npz") as z:
        leaves, treedef = jax.tree.flatten(template)
        if len([k for k in z.files if k.startswith("a")]) != len(leaves):
            raise RunDirError(f"{run_dir}/checkpoint.npz: does not match the config")
        new = []
        for i, t in enumerate(leaves):
            a = z[f"a{i}"]
            if a.shape != t.shape:
                raise RunDirError(
                    f"{run_dir}/checkpoint.npz: array {i} has shape {a.shape}, config needs "
                    f"{t.shape}")
            new.append(jnp.asarray(a, t.dtype))
        return jax.tree.unflatten(treedef, new), int(z["generations_done"])


def save_evaluated(run_dir: Path, objectives: list, fallen: list) -> None:
    """Every gait evaluated so far: evaluated.npz with objectives (G, S, M, 3) and fallen
    (G, S, M), rewritten atomically after each generation (beside the checkpoint)."""
    tmp = run_dir / "evaluated.tmp.npz"
    with open(tmp, "wb") as fh:
        np.savez(fh, objectives=np.stack(objectives), fallen=np.stack(fallen))
    os.replace(tmp, run_dir / "evaluated.npz")


def read_evaluated(run_dir: Path) -> tuple:
    """(objectives (G, S, M, 3), fallen (G, S, M)) of ``evaluated.npz``; () if there is none."""
    path = Path(run_dir) / "evaluated.npz"
    if not path.exists():
        return ()
    with np.load(path) as z:
        return z["objectives"], z["fallen"]


def load_evaluated(run_dir: Path, done: int) -> tuple[list, list]:
    """The first `done` generations of ``evaluated.npz`` as lists, to append to (resume)."""
    found = read_evaluated(run_dir) if done else ()
    if not found:
        return [], []
    return list(found[0][:done]), list(found[1][:done])


# --- results.csv and results_seeds.csv ---------------------------------------------------------

def _g(v):
    """CSV number: 6 significant digits (1/3 -> 0.333333)."""
    return f"{float(v):.6g}"


def _gene(v):
    """CSV gene: 9 significant digits, enough to round-trip a float32 exactly, so a replay of a
    results.csv row re-simulates the very genome that was scored."""
    return f"{float(v):.9g}"


def _write_csv(path, header, rows):
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def write_results_csv(run_dir: Path, names, weights, objectives, fx, genomes,
                      spread=None) -> None:
    """``results.csv``: one row per weight vector (header :data:`RESULTS_HEADER`, plus
    :data:`SPREAD_HEADER` given the (W, 7) `spread` of a run over randomised worlds), numbers
    with 6 significant digits, genes with 9 (a float32 round-trips)."""
    rows = [[name, *map(_g, weights[i]), *map(_g, objectives[i]), _g(fx[i]),
             *map(_gene, genomes[i])] for i, name in enumerate(names)]
    header = RESULTS_HEADER
    if spread is not None:
        spread = np.asarray(spread, np.float64).reshape(len(names), len(SPREAD_HEADER))
        header = RESULTS_HEADER + SPREAD_HEADER
        rows = [r + [_g(v) for v in spread[i]] for i, r in enumerate(rows)]
    _write_csv(Path(run_dir) / "results.csv", header, rows)


def write_seed_results_csv(run_dir: Path, names, weights, objectives_s, fx_s, genomes_s,
                           seeds) -> None:
    """``results_seeds.csv``: one row per (weight vector, seed), weight-vector major."""
    _write_csv(Path(run_dir) / "results_seeds.csv", SEED_RESULTS_HEADER, [
        [name, str(seeds[s]), *map(_g, weights[i]), *map(_g, objectives_s[s, i]),
         _g(fx_s[s, i]), *map(_gene, genomes_s[s, i])]
        for i, name in enumerate(names) for s in range(len(seeds))])


@dataclasses.dataclass(frozen=True)
class ResultRow:
    """One row of a run's ``results.csv`` with the run's physics settings.

    Attributes:
      name: weight-vector name, e.g. "T2".
      weights: (3,) (w_a, w_v, w_wsm).
      objectives: (3,) vibration (g), velocity (mm/s), wsm (mm) found by the run.
      fx: the row's Tchebycheff value f(x).
      genome: (7,) float32, degrees x6 and rad/s.
      seconds: the run's ``eval.seconds`` (s).
      timestep_ms: the run's ``physics.timestep_ms`` (None: the model's).
      config: the run's config (None: a run directory without config.yaml: the defaults).
    """

    name: str
    weights: np.ndarray
    objectives: np.ndarray
    fx: float
    genome: np.ndarray
    seconds: float
    timestep_ms: float | None
    config: config_lib.Config | None = None


def load_results(run_dir) -> list[ResultRow]:
    """All rows of ``run_dir/results.csv``, with ``run_dir/config.yaml``'s physics settings.

    A run directory without ``config.yaml`` gets the defaults (12 s, the model's timestep).

    Raises:
      RunDirError: not a run directory, or a malformed results.csv or config.yaml.
    """
    run_dir = Path(run_dir)
    csv_path = run_dir / "results.csv"
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir}: not a directory")
    if not csv_path.is_file():
        raise RunDirError(f"{run_dir}: not a finished run directory (no results.csv)")
    seconds, timestep_ms, cfg = 12.0, None, None
    if (run_dir / "config.yaml").is_file():
        try:
            cfg = config_lib.load(run_dir / "config.yaml")
        except (ValueError, OSError) as e:
            raise RunDirError(f"{run_dir / 'config.yaml'}: {e}") from None
        seconds, timestep_ms = float(cfg.eval.seconds), cfg.physics.timestep_ms
    rows = []
    with open(csv_path, newline="") as fh:
        for rec in csv.DictReader(fh):
            try:
                rows.append(ResultRow(
                    name=rec["name"],
                    weights=np.array([float(rec[k]) for k in ("w_a", "w_v", "w_wsm")]),
                    objectives=np.array([float(rec[k]) for k in OBJECTIVES]),
                    fx=float(rec["fx"]),
                    genome=np.array([float(rec[g]) for g in GENES], np.float32),
                    seconds=seconds, timestep_ms=timestep_ms, config=cfg))
            except (KeyError, TypeError, ValueError) as e:
                raise RunDirError(f"{csv_path}: malformed row {rec.get('name')!r} ({e})") from None
    return rows


def load_result(run_dir, name: str) -> ResultRow:
    """The row ``name`` of a run's results (see :func:`load_results`).

    Raises:
      RunDirError: bad run directory or unknown name (the message lists the known ones).
    """
    rows = load_results(run_dir)
    for row in rows:
        if row.name == name:
            return row
    raise RunDirError(f"{run_dir}: no result named {name!r} (known: "
                      f"{', '.join(r.name for r in rows) or 'none'})")
