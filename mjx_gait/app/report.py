"""Results tables and statistics of a finished run (results.md), beside the paper's Table 1.

Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a Quadruped Robot
Locomotion using a Genetic Algorithm". The paper reports, per weight vector T1..T19, the
objectives of the best gait and its Tchebycheff value f(x) (Table 1). This module writes the
same table for our run, beside the paper's numbers:

* :func:`write_results` -> ``results.csv`` (through :mod:`mjx_gait.app.rundir`), ``results.md``
  (Table 1 form, agreement with the paper, the genomes);
* :func:`write_seed_results` -> ``results_seeds.csv`` and an "Over seeds" section of
  ``results.md`` (call it after :func:`write_results`, which rewrites ``results.md``);
* :func:`append_hypervolume` -> a "Hypervolume" section of ``results.md``;
* ``report.html`` is :mod:`mjx_gait.app.page`, its clips :mod:`mjx_gait.app.clips`.

Objective arrays are ``(..., 3)`` with columns (vibration g, velocity mm/s, wsm mm) as
reported (all positive), genomes ``(..., 7)`` in the order of :data:`mjx_gait.sim.genome.GENES`
(degrees, rad/s).
"""

import math
import pathlib
import re

import numpy as np

from mjx_gait.app import results, safeio
from mjx_gait.sim.genome import GENES, UNITS as GENE_UNITS
from mjx_gait.opt.scalarize import (OBJECTIVE_LABELS, OBJECTIVE_UNITS, OBJECTIVES, PAPER_NAMES,
                                    PAPER_WEIGHTS, paper_rows, paper_table)

_UNIT_LABELS = list(OBJECTIVE_LABELS.values())

# Tolerance for "these are the paper's weights": accepts the paper's printed 0.3333 for 1/3.
_WEIGHT_ATOL = 1e-4
_SEEDS_HEADING = "## Over seeds"
_DASH = "—"
_DAGGER = "†"


def _fixed(v, digits):
    v = float(v)
    return f"{v:.{digits}f}" if math.isfinite(v) else str(v)


def _fmt_weight(v):
    return f"{float(v):.4g}"


# Markdown formats per quantity, close to the paper's printed precision.
_MD_FORMAT = {
    "vibration": lambda v: _fixed(v, 4),
    "velocity": lambda v: _fixed(v, 1),
    "wsm": lambda v: _fixed(v, 1),
    "fx": lambda v: _fixed(v, 4),
}


def _paper_match(name, weights):
    """The paper's Table-1 row if ``name`` is a paper name and ``weights`` (3,) are its weights."""
    if name not in PAPER_NAMES:
        return None
    paper_w = PAPER_WEIGHTS[PAPER_NAMES.index(name)].astype(np.float64)
    if not np.allclose(np.asarray(weights, np.float64), paper_w, rtol=0, atol=_WEIGHT_ATOL):
        return None
    return paper_rows()[name]


def _paper_cells(name, weights, inconsistent):
    """The paper's (vibration, velocity, wsm, f(x)) cells for a row, '—' where it has none;
    a dagger marks the f(x) values eq. 2 does not reproduce."""
    paper = _paper_match(name, weights)
    if paper is None:
        return [_DASH] * 4
    cells = [_MD_FORMAT[k](getattr(paper, k)) for k in (*OBJECTIVES, "fx")]
    if name in inconsistent:
        cells[-1] += _DAGGER
    return cells


def _fx_note(reference) -> str:
    """What the table's numbers are: units and the f(x) definition with its reference point."""
    ref = ", ".join(f"{float(v):.6g}" for v in np.asarray(reference, np.float64).reshape(3))
    return ("Units: vibration in g (std of the body accelerometer per axis, summed), velocity in "
            "mm/s, WSM (wide stability margin) in mm. f(x) = max_i w_i |F_i - m_i| with m = "
            f"(vibration, -velocity, -WSM) and the reference point F = ({ref}) in (g, mm/s, mm). "
            "The paper columns are its Table 1, shown only where the row's name and weights are "
            "the paper's (else '—').")


def _inconsistent_note() -> str:
    """The note on the paper rows whose f(x) its own eq. 2 does not reproduce."""
    rows = _inconsistent_rows()
    gave = ", ".join(f"{n}: {v}" for n, v in rows if v is not None)
    return (f"{_DAGGER} The paper's f(x) for {', '.join(n for n, _ in rows)} is inconsistent with "
            f"its own eq. 2 applied to its printed objectives and weights (eq. 2 gives {gave}); "
            "the value shown is the one printed.")


def _inconsistent_rows():
    """Names of the paper rows whose f(x) eq. 2 does not reproduce, with the value it gives."""
    out = []
    for row in paper_table():
        if row.note.startswith("inconsistent"):
            m = re.search(r"formula gives ([-+0-9.eE]+)", row.note)
            out.append((row.name, m.group(1) if m else None))
    return out


def _check(names, arrays):
    """Validates trailing shapes against ``names``; returns float64 arrays.

    Args:
      names: the W names.
      arrays: ``{label: (array, tail)}``; each array must end in shape ``(W, *tail)``.
    """
    out = {}
    for label, (a, tail) in arrays.items():
        a = np.asarray(a, np.float64)
        want = (len(names), *tail)
        if a.ndim < len(want) or a.shape[a.ndim - len(want):] != want:
            raise ValueError(
                f"{label} must end in shape {want} (one row per name), got {a.shape}")
        out[label] = a
    return out


def _md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def write_results(run_dir, names, weights, objectives, fx, genomes, reference, spread=None):
    """Writes ``results.csv`` and ``results.md``: the best gait per weight vector.

    ``results.csv`` has the header :data:`mjx_gait.app.results.RESULTS_HEADER` (plus
    :data:`mjx_gait.app.results.SPREAD_HEADER` with `spread`) and one row per weight vector,
    numbers with 6 significant digits. ``results.md`` holds the table in the form of the
    paper's Table 1 (ours beside the paper's numbers where the row's name is a paper name
    T1..T19 *and* its weights are the paper's, else '—'), a note on the paper rows whose
    f(x) is inconsistent with its own eq. 2, and the genomes. It is rewritten from scratch,
    so call :func:`write_seed_results` after this.

    Args:
      run_dir: directory to write into (created if missing).
      names: W weight-vector names, e.g. ``["T1", ..., "T19"]``.
      weights: weights (W, 3), columns (w_a, w_v, w_wsm).
      objectives: best objectives (W, 3), columns (vibration g, velocity mm/s, wsm mm).
      fx: their Tchebycheff values f(x), shape (W,), mixed units as in the paper.
      genomes: the best genomes (W, 7), order of :data:`mjx_gait.sim.genome.GENES` (deg, rad/s).
      reference: reference point F (3,) on (vibration, -velocity, -wsm): (g, mm/s, mm).
      spread: None, or (W, 7) the spread over randomised worlds: appended to ``results.csv``
        as the columns :data:`SPREAD_HEADER` (absent without it, so a nominal run's file is
        unchanged).

    Raises:
      ValueError: an array's shape does not match ``names``.
    """
    run_dir = pathlib.Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    names = [str(n) for n in names]
    a = _check(names, {"weights": (weights, (3,)), "objectives": (objectives, (3,)),
                       "fx": (fx, ()), "genomes": (genomes, (len(GENES),))})
    for label, ndim in (("weights", 2), ("objectives", 2), ("fx", 1), ("genomes", 2)):
        if a[label].ndim != ndim:
            raise ValueError(f"{label} must have {ndim} dimensions, got shape {a[label].shape}")
    weights, objectives, fx, genomes = a["weights"], a["objectives"], a["fx"], a["genomes"]
    reference = np.asarray(reference, np.float64).reshape(3)

    results.write_results_csv(run_dir, names, weights, objectives, fx, genomes, spread)

    inconsistent = dict(_inconsistent_rows())
    rows = []
    for i, name in enumerate(names):
        ours = [_MD_FORMAT[k](v) for k, v in zip((*OBJECTIVES, "fx"), (*objectives[i], fx[i]))]
        theirs = _paper_cells(name, weights[i], inconsistent)
        rows.append([name, *map(_fmt_weight, weights[i]), *ours, *theirs])
    units = _UNIT_LABELS
    header = ["T", "w_a", "w_v", "w_wsm", *units, "f(x)",
              *(f"paper {u}" for u in units), "paper f(x)"]

    lines = [
        "# Results",
        "",
        "Best gait per weight vector, in the form of Table 1 of Oliveira et al. "
        + _fx_note(reference),
        "",
        _md_table(header, rows),
        "",
        _inconsistent_note(),
        "",
        *_agreement_lines(names, objectives),
        "## Genomes",
        "",
        _md_table(["T", *(f"{g} ({u})" for g, u in zip(GENES, GENE_UNITS))],
                  [[name, *(_fixed(v, 2) for v in genomes[i])] for i, name in enumerate(names)]),
        "",
    ]
    safeio.atomic_write(run_dir / "results.md", "\n".join(lines))


def _ranks(a: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 of a 1-D array, ties given their mean rank."""
    order = np.argsort(a, kind="stable")
    ranks = np.empty(len(a))
    ranks[order] = np.arange(len(a))
    for v in np.unique(a):
        tie = a == v
        ranks[tie] = ranks[tie].mean()
    return ranks


def spearman(a, b) -> float:
    """Spearman rank correlation of two 1-D arrays (NaN pairs dropped; NaN if < 3 left)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return float("nan")
    ra, rb = _ranks(a[ok]), _ranks(b[ok])
    if ra.std() == 0 or rb.std() == 0:
        return float("nan")
    return float(np.corrcoef(ra, rb)[0, 1])


def agreement(names, objectives) -> dict:
    """How a run's best objectives follow the paper's Table 1 over the rows both have.

    Returns {objective: {"spearman": rho over the rows, "median_difference": median of ours -
    paper (the objective's unit; signed: > 0 ours larger), "median_ratio": median of ours /
    paper over the rows where both have the same sign (a ratio across a sign change reads as
    nothing; NaN if there are none), "ratio_rows": how many rows that was}} for vibration,
    velocity and WSM, and "rows": how many rows were compared (names T1..T19).
    """
    paper = paper_rows()
    idx = [i for i, n in enumerate(names) if n in paper]
    ours = np.asarray(objectives, np.float64)[idx]
    theirs = np.array([paper[names[i]].objectives for i in idx], np.float64).reshape(-1, 3)
    out = {"rows": len(idx)}
    for k, name in enumerate(OBJECTIVES):
        diff = ours[:, k] - theirs[:, k]
        diff = diff[np.isfinite(diff)]
        same = (np.sign(ours[:, k]) == np.sign(theirs[:, k])) & (theirs[:, k] != 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = ours[same, k] / theirs[same, k]
        ratio = ratio[np.isfinite(ratio)]
        out[name] = {"spearman": spearman(ours[:, k], theirs[:, k]),
                     "median_difference": float(np.median(diff)) if len(diff) else float("nan"),
                     "median_ratio": float(np.median(ratio)) if len(ratio) else float("nan"),
                     "ratio_rows": int(len(ratio))}
    return out


AGREEMENT_NOTE = ("Spearman rank correlation of our best objectives with Table 1's (1: the "
                  "same order of the rows), the median difference ours - paper (signed, in "
                  "the objective's unit) and the median ratio ours / paper over the rows "
                  "where both have the same sign (1: the same scale; n: those rows).")
"""What the agreement table's columns mean (results.md and report.html)."""

AGREEMENT_HEADER = ["objective", "Spearman rho", "median ours - paper", "median ours / paper"]


def agreement_rows(names, objectives) -> tuple[int, list[list[str]]]:
    """(rows compared, the agreement table's rows as text); 0 rows when fewer than 3 match."""
    a = agreement(names, objectives)
    if a["rows"] < 3:
        return 0, []
    units = dict(zip(OBJECTIVES, OBJECTIVE_UNITS))
    return a["rows"], [
        [k, _fixed(a[k]["spearman"], 2),
         f"{a[k]['median_difference']:+.3g} {units[k]}",
         f"{_fixed(a[k]['median_ratio'], 2)} (n = {a[k]['ratio_rows']})"] for k in OBJECTIVES]


def _agreement_lines(names, objectives) -> list[str]:
    n, rows = agreement_rows(names, objectives)
    if not n:
        return []
    return ["## Agreement with the paper", "",
            f"Over the {n} rows that are the paper's: {AGREEMENT_NOTE}", "",
            _md_table(AGREEMENT_HEADER, rows), ""]


def write_seed_results(run_dir, names, weights, objectives_s, fx_s, genomes_s, seeds=None):
    """Writes ``results_seeds.csv`` and the "Over seeds" section of ``results.md``.

    ``results_seeds.csv`` has the header :data:`mjx_gait.app.results.SEED_RESULTS_HEADER`, one row per (weight
    vector, seed), weight-vector major. If S > 1 the section "Over seeds" (mean ± sample std,
    ddof = 1, of each objective and f(x) per weight vector, non-finite seeds left out) is
    appended to ``results.md``, replacing one written before; with S == 1 only the csv is
    written.

    Args:
      run_dir: directory to write into (created if missing).
      names: W weight-vector names.
      weights: weights (W, 3), columns (w_a, w_v, w_wsm).
      objectives_s: best objectives per seed (S, W, 3): (vibration g, velocity mm/s, wsm mm).
      fx_s: their f(x), shape (S, W).
      genomes_s: best genomes per seed (S, W, 7), order of :data:`mjx_gait.sim.genome.GENES`.
      seeds: S seed labels for the ``seed`` column; default ``0..S-1``.

    Raises:
      ValueError: an array's shape does not match ``names`` or the others' S.
    """
    run_dir = pathlib.Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    names = [str(n) for n in names]
    a = _check(names, {"weights": (weights, (3,)), "objectives_s": (objectives_s, (3,)),
                       "fx_s": (fx_s, ()), "genomes_s": (genomes_s, (len(GENES),))})
    weights, obj, fx, gen = a["weights"], a["objectives_s"], a["fx_s"], a["genomes_s"]
    if weights.ndim != 2 or obj.ndim != 3 or fx.ndim != 2 or gen.ndim != 3:
        raise ValueError(
            f"expected weights (W, 3), objectives_s (S, W, 3), fx_s (S, W), genomes_s (S, W, 7);"
            f" got {weights.shape}, {obj.shape}, {fx.shape}, {gen.shape}")
    num_s = obj.shape[0]
    if fx.shape[0] != num_s or gen.shape[0] != num_s:
        raise ValueError(f"objectives_s, fx_s, genomes_s disagree on S: "
                         f"{obj.shape[0]}, {fx.shape[0]}, {gen.shape[0]}")
    seeds = list(range(num_s)) if seeds is None else list(seeds)
    if len(seeds) != num_s:
        raise ValueError(f"seeds has {len(seeds)} labels for S = {num_s}")

    results.write_seed_results_csv(run_dir, names, weights, obj, fx, gen, seeds)

    md_path = run_dir / "results.md"
    text = md_path.read_text() if md_path.exists() else "# Results\n"
    cut = text.find("\n" + _SEEDS_HEADING)
    if cut >= 0:
        text = text[:cut + 1]
    if num_s <= 1:
        safeio.atomic_write(md_path, text)
        return

    values = np.concatenate([obj, fx[..., None]], axis=-1)  # (S, W, 4)
    rows = []
    for i, name in enumerate(names):
        finite = np.all(np.isfinite(values[:, i]), axis=-1)
        v = values[finite, i]
        cells = []
        for k, key in enumerate((*OBJECTIVES, "fx")):
            if len(v) == 0:
                cells.append(_DASH)
                continue
            std = np.std(v[:, k], ddof=1) if len(v) > 1 else float("nan")
            cells.append(f"{_MD_FORMAT[key](v[:, k].mean())} ± {_MD_FORMAT[key](std)}")
        best = _MD_FORMAT["fx"](v[:, 3].min()) if len(v) else _DASH
        rows.append([name, *map(_fmt_weight, weights[i]), *cells, best, f"{len(v)}/{num_s}"])
    units = _UNIT_LABELS
    section = [
        _SEEDS_HEADING,
        "",
        f"Best gait per weight vector and seed, {num_s} seeds: mean ± sample standard deviation "
        "(ddof = 1) over the seeds whose values are all finite (column n).",
        "",
        _md_table(["T", "w_a", "w_v", "w_wsm", *units, "f(x)", "best f(x)", "n"], rows),
        "",
    ]
    if not text.endswith("\n"):
        text += "\n"
    safeio.atomic_write(md_path, text + ("\n" if not text.endswith("\n\n") else "")
                        + "\n".join(section))


def hypervolume_lines(hv: dict) -> tuple[str, list[str]]:
    """(the note, the items) of the "Hypervolume" section (results.md and report.html)."""
    ref = ", ".join(f"{v:g}" for v in hv["reference"])
    note = ("Exact 3-D hypervolume (moocore) of non-dominated sets in the minimised space "
            f"m = (vibration g, -velocity mm/s, -WSM mm), reference point ({ref}); fallen gaits "
            "excluded.")
    items = [f"the best gait of each weight vector: {hv['bests']:.1f}"]
    if "evaluated_all" in hv:
        per = np.asarray(hv["evaluated_per_seed"])
        spread = f" (per seed {per.mean():.1f} ± {per.std(ddof=1):.1f})" if len(per) > 1 else ""
        items.append(f"every gait evaluated: {hv['evaluated_all']:.1f}{spread}")
    return note, items


def append_hypervolume(run_dir, hv: dict) -> None:
    """Appends the "Hypervolume" section (:func:`mjx_gait.opt.hypervolume.summary`) to results.md."""
    note, items = hypervolume_lines(hv)
    lines = ["", "## Hypervolume", "", note, "", *(f"- {i}" for i in items)]
    md_path = pathlib.Path(run_dir) / "results.md"  # rewritten whole: never half appended
    text = md_path.read_text() if md_path.exists() else ""
    safeio.atomic_write(md_path, text + "\n".join(lines) + "\n")
