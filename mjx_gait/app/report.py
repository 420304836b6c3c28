"""Results tables and the HTML report of a finished run, beside the paper's Table 1.

Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a Quadruped Robot
Locomotion using a Genetic Algorithm". The paper reports, per weight vector T1..T19, the
objectives of the best gait and its Tchebycheff value f(x) (Table 1). This module writes the
same table for our run, beside the paper's numbers:

* :func:`write_results` -> ``results.csv`` (through :mod:`mjx_gait.app.rundir`), ``results.md``
  (Table 1 form, agreement with the paper, the genomes);
* :func:`write_seed_results` -> ``results_seeds.csv`` and an "Over seeds" section of
  ``results.md`` (call it after :func:`write_results`, which rewrites ``results.md``);
* :func:`append_hypervolume` -> a "Hypervolume" section of ``results.md``;
* :func:`write_html` -> ``report.html`` (the table beside the paper's, the figures of
  :mod:`mjx_gait.app.figures`, and a clip of each weight vector's best gait in ``videos/``).

Objective arrays are ``(..., 3)`` with columns (vibration g, velocity mm/s, wsm mm) as
reported (all positive), genomes ``(..., 7)`` in the order of :data:`mjx_gait.sim.genome.GENES`
(degrees, rad/s).
"""

import html
import json
import math
import pathlib
import re
import sys
import time
from urllib.parse import quote

import jax
import numpy as np
from PIL import features

from mjx_gait import config as config_lib
from mjx_gait.app import figures as figures_lib
from mjx_gait.app import rundir
from mjx_gait.sim.genome import GENES, UNITS as GENE_UNITS
from mjx_gait.app.rundir import RESULTS_HEADER
from mjx_gait.opt.scalarize import (OBJECTIVE_LABELS, OBJECTIVES, PAPER_NAMES, PAPER_REFERENCE,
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

    ``results.csv`` has the header :data:`mjx_gait.app.rundir.RESULTS_HEADER` (plus
    :data:`mjx_gait.app.rundir.SPREAD_HEADER` with `spread`) and one row per weight vector,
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

    rundir.write_results_csv(run_dir, names, weights, objectives, fx, genomes, spread)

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
    (run_dir / "results.md").write_text("\n".join(lines))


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

    Returns {objective: {"spearman": rho over the rows, "median_ratio": median of ours /
    paper}} for vibration, velocity and WSM, and "rows": how many rows were compared (rows
    whose name is a paper name T1..T19).
    """
    paper = paper_rows()
    idx = [i for i, n in enumerate(names) if n in paper]
    ours = np.asarray(objectives, np.float64)[idx]
    theirs = np.array([paper[names[i]].objectives for i in idx], np.float64).reshape(-1, 3)
    out = {"rows": len(idx)}
    for k, name in enumerate(OBJECTIVES):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = ours[:, k] / theirs[:, k]
        ratio = ratio[np.isfinite(ratio)]
        out[name] = {"spearman": spearman(ours[:, k], theirs[:, k]),
                     "median_ratio": float(np.median(ratio)) if len(ratio) else float("nan")}
    return out


def _agreement_lines(names, objectives) -> list[str]:
    a = agreement(names, objectives)
    if a["rows"] < 3:
        return []
    rows = [[k, _fixed(a[k]["spearman"], 2), _fixed(a[k]["median_ratio"], 2)]
            for k in OBJECTIVES]
    return ["## Agreement with the paper", "",
            f"Over the {a['rows']} rows that are the paper's: Spearman rank correlation of our "
            "best objectives with Table 1's (1: the same order of the rows) and the median of "
            "ours / paper (1: the same scale).", "",
            _md_table(["objective", "Spearman rho", "median ours / paper"], rows), ""]


def write_seed_results(run_dir, names, weights, objectives_s, fx_s, genomes_s, seeds=None):
    """Writes ``results_seeds.csv`` and the "Over seeds" section of ``results.md``.

    ``results_seeds.csv`` has the header :data:`mjx_gait.app.rundir.SEED_RESULTS_HEADER`, one row per (weight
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

    rundir.write_seed_results_csv(run_dir, names, weights, obj, fx, gen, seeds)

    md_path = run_dir / "results.md"
    text = md_path.read_text() if md_path.exists() else "# Results\n"
    cut = text.find("\n" + _SEEDS_HEADING)
    if cut >= 0:
        text = text[:cut + 1]
    if num_s <= 1:
        md_path.write_text(text)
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
    md_path.write_text(text + ("\n" if not text.endswith("\n\n") else "") + "\n".join(section))


def append_hypervolume(run_dir, hv: dict) -> None:
    """Appends the "Hypervolume" section (:func:`mjx_gait.opt.hypervolume.summary`) to results.md."""
    ref = ", ".join(f"{v:g}" for v in hv["reference"])
    lines = ["", "## Hypervolume", "",
             "Exact 3-D hypervolume (moocore) of non-dominated sets in the minimised space "
             f"m = (vibration g, -velocity mm/s, -WSM mm), reference point ({ref}); fallen gaits "
             "excluded.", "",
             f"- the best gait of each weight vector: {hv['bests']:.1f}"]
    if "evaluated_all" in hv:
        per = np.asarray(hv["evaluated_per_seed"])
        spread = f" (per seed {per.mean():.1f} ± {per.std(ddof=1):.1f})" if len(per) > 1 else ""
        lines.append(f"- every gait evaluated: {hv['evaluated_all']:.1f}{spread}")
    with open(pathlib.Path(run_dir) / "results.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------
# HTML report

REPORT_FIGURES = (
    *((f"{stem}.png", title) for stem, (_, _, title) in figures_lib.FIGURES.items()),
    ("convergence.png", figures_lib.CONVERGENCE_CAPTION),
)
"""Images the HTML report shows, when the run directory has them, with their captions."""

REPORT_LINKS = ("results.md", "results.csv", "results_seeds.csv", "config.yaml", "run.json",
                "history.jsonl")
"""Files the HTML report links to, when present."""

CLIP_SECONDS = 4.0
"""Default length (s of gait, after the settle) of the report's clips."""

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.45em; text-align: right; }
th { background: #f2f2f2; text-align: center; } td:first-child { text-align: left; }
td.paper, th.paper { background: #f7f7fb; color: #555; font-style: italic; }
.meta, .note { color: #555; font-size: 0.9em; }
.figs, .clips { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
.figs figure { width: 560px; } .clips figure { width: 320px; }
figcaption { font-size: 0.8em; color: #444; }
"""


def _row_cells(row: rundir.ResultRow) -> dict:
    """A results.csv row as {column: value} (the columns of :data:`RESULTS_HEADER`)."""
    values = (*row.weights, *row.objectives, row.fx, *row.genome)
    return {"name": row.name, **dict(zip(RESULTS_HEADER[1:], map(float, values)))}


def _clip_filename(name, suffix):
    """A safe file name for a weight vector's clip: ``T2.gif``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) + suffix


def _html_results_table(rows, clips):
    """Table 1 form: weights, ours, the paper's (where name and weights match), clip links.

    Args:
      rows: parsed ``results.csv`` rows.
      clips: ``{name: relative path}`` of the rendered clips; no clip column if empty.
    """
    inconsistent = dict(_inconsistent_rows())
    units = _UNIT_LABELS
    head = (
        "<tr><th rowspan='2'>T</th><th colspan='3'>weights</th><th colspan='4'>ours</th>"
        "<th class='paper' colspan='4'>paper (Table 1)</th>"
        + ("<th rowspan='2'>gait</th>" if clips else "") + "</tr>\n<tr>"
        + "".join(f"<th>{w}</th>" for w in ("w_a", "w_v", "w_wsm"))
        + "".join(f"<th>{html.escape(u)}</th>" for u in (*units, "f(x)"))
        + "".join(f"<th class='paper'>{html.escape(u)}</th>" for u in (*units, "f(x)"))
        + "</tr>")
    body = []
    for r in rows:
        name = r["name"]
        weights = [r["w_a"], r["w_v"], r["w_wsm"]]
        ours = [_MD_FORMAT[k](r[k]) for k in (*OBJECTIVES, "fx")]
        theirs = _paper_cells(name, weights, inconsistent)
        link = ""
        if clips:
            link = (f"<td><a href='#gait-{html.escape(name, quote=True)}'>clip</a></td>"
                    if name in clips else f"<td>{_DASH}</td>")
        body.append(
            f"<tr><td>{html.escape(name)}</td>"
            + "".join(f"<td>{_fmt_weight(w)}</td>" for w in weights)
            + "".join(f"<td>{html.escape(v)}</td>" for v in ours)
            + "".join(f"<td class='paper'>{html.escape(v)}</td>" for v in theirs)
            + link + "</tr>")
    return "<table>\n" + head + "\n" + "\n".join(body) + "\n</table>"


def _html_genome_table(rows):
    head = "<tr><th>T</th>" + "".join(
        f"<th>{html.escape(g)} ({html.escape(u)})</th>" for g, u in zip(GENES, GENE_UNITS))
    body = ["<tr><td>" + html.escape(r["name"]) + "</td>"
            + "".join(f"<td>{_fixed(r[g], 2)}</td>" for g in GENES) + "</tr>" for r in rows]
    return "<table>\n" + head + "</tr>\n" + "\n".join(body) + "\n</table>"


def _worst_world(res):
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


def _render_clips(run_dir, rows, seconds, fps, width, height, suffix, log):
    """Renders each row's best gait into ``run_dir/videos`` and, for a run over randomised
    worlds, the same gait in its worst world; returns ({name: file}, {name: (file, caption)},
    notes)."""
    # MuJoCo rendering; imported only when videos are wanted
    from mjx_gait.app import render, trajectory, video as video_lib
    from mjx_gait.sim import model

    clips, worst, notes = {}, {}, []
    try:
        results = {r.name: r for r in rundir.load_results(run_dir)}
        if suffix == ".mp4" and video_lib.ffmpeg_exe() is None:
            raise render.ReplayError("MP4 needs ffmpeg (Debian: apt-get install ffmpeg, or "
                                     "pip install imageio-ffmpeg); use video_format='gif'")
        cfg = next((r.config for r in results.values() if r.config is not None), None)
        m = None if cfg is None else model.load(cfg.physics_options())  # the run's robot
        renderer = render.FrameRenderer(width, height, fast=True, m=m)
    except render.ReplayError as e:
        print(f"report: no gait videos: {e}", file=log)
        return clips, worst, [f"Gait videos were not rendered: {e}"]
    videos = run_dir / "videos"
    videos.mkdir(exist_ok=True)
    with renderer:
        for r in rows:
            res = results.get(r["name"])
            if res is None or not np.all(np.isfinite(res.genome)):
                notes.append(f"{r['name']}: no genome, no clip")
                continue
            try:
                traj = trajectory.simulate(res.genome, seconds, res.timestep_ms, res.config)
                path = videos / _clip_filename(res.name, suffix)
                video_lib.render_clip(
                    traj, path, renderer, fps, start_s=traj.gait_start_s, seconds=seconds,
                    header=video_lib.clip_header(res.name, res.weights, res.objectives))
                clips[res.name] = f"videos/{path.name}"
                found = _worst_world(res)
                if found is not None:
                    wtraj, world, caption = found
                    wpath = videos / _clip_filename(res.name + "_worst", suffix)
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


def write_html(run_dir, video: bool = True, seconds: float | None = None, *,
               fps: float = 15.0, width: int = 320, height: int = 240,
               video_format: str | None = None, log=None) -> pathlib.Path:
    """Writes ``run_dir/report.html``: the results beside the paper's, the plots and the gaits.

    The page is self-contained apart from files of the run directory, which it references by
    relative paths (so it can be moved or opened offline with the directory): the results
    table in Table-1 form with the paper's numbers beside ours (from ``results.csv`` and
    :func:`mjx_gait.opt.scalarize.paper_table`), the genomes, the figures of
    :data:`REPORT_FIGURES` that exist, links to :data:`REPORT_LINKS` that exist and, with
    ``video``, one clip per weight vector of its best gait re-simulated with MuJoCo C
    (:mod:`mjx_gait.replay`) in ``run_dir/videos/<name>.webp`` (or ``.gif``, ``.mp4``),
    rewritten on every call. No JavaScript, no external resources. If no clip can be
    rendered (e.g. no offscreen OpenGL), the page says why and is still written.

    Args:
      run_dir: a run directory with ``results.csv`` (``config.yaml`` gives the timestep).
      video: render the clips.
      seconds: clip length (s of gait, after the 0.75 s settle, which is simulated but not
        shown); None: :data:`CLIP_SECONDS` (4 s).
      fps: clip frames per second.
      width: clip width (px).
      height: clip height (px).
      video_format: ``"webp"`` (animated WebP shown as an image: ~0.3 MB per 4 s clip at
        320x240), ``"gif"`` (~0.9 MB, plays in any viewer) or ``"mp4"`` (needs ffmpeg); None:
        webp if Pillow supports it, else gif.
      log: text stream for progress and warnings (default ``sys.stderr``).

    Returns:
      The path of ``report.html``.

    Raises:
      FileNotFoundError: ``run_dir`` has no ``results.csv``.
      ValueError: bad ``seconds``, ``fps`` or ``video_format``.
    """
    log = sys.stderr if log is None else log
    run_dir = pathlib.Path(run_dir)
    csv_path = run_dir / "results.csv"
    if not csv_path.is_file():
        raise FileNotFoundError(f"{csv_path}: no results to report")
    seconds = CLIP_SECONDS if seconds is None else float(seconds)
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if video_format is None:
        video_format = "webp" if features.check("webp") else "gif"
    if video_format not in ("webp", "gif", "mp4"):
        raise ValueError(f"video_format must be 'webp', 'gif' or 'mp4', got {video_format!r}")
    rows = [_row_cells(r) for r in rundir.load_results(run_dir)]

    clips, worst, notes = {}, {}, []
    if video:
        t0 = time.perf_counter()
        clips, worst, notes = _render_clips(run_dir, rows, seconds, fps, width, height,
                                            "." + video_format, log)
        if clips:
            print(f"report: {len(clips)} gait clips in {run_dir / 'videos'} "
                  f"({time.perf_counter() - t0:.0f} s)", file=log)

    meta = []
    run_json = run_dir / "run.json"
    if run_json.is_file():
        try:
            info = json.loads(run_json.read_text())
            meta.append(", ".join(f"{k} {info[k]}" for k in
                                  ("backend", "device", "timestep_s", "physics_steps_per_eval",
                                   "started") if k in info))
        except (ValueError, OSError):
            pass
    reference = PAPER_REFERENCE
    config_path = run_dir / "config.yaml"
    if config_path.is_file():
        try:
            cfg = config_lib.load(config_path)
            meta.append(f"population {cfg.ga.population}, generations {cfg.ga.generations}, "
                        f"seeds {cfg.seeds}, gait {cfg.eval.seconds:g} s per evaluation")
            reference = cfg.scalarize.reference
        except (ValueError, OSError):
            pass

    def src(rel):
        return html.escape(quote(rel), quote=True)

    def media(rel, alt):
        if rel.endswith(".mp4"):
            return (f"<video src='{src(rel)}' width='{width}' height='{height}' "
                    "autoplay loop muted playsinline controls></video>")
        return (f"<img src='{src(rel)}' width='{width}' height='{height}' "
                f"alt='{html.escape(alt, quote=True)}'>")

    title = f"mjx_gait run {run_dir.resolve().name}"
    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        *(f"<p class='meta'>{html.escape(m)}</p>" for m in meta),
    ]
    links = [name for name in REPORT_LINKS if (run_dir / name).is_file()]
    if links:
        parts.append("<p class='meta'>Files: " + " · ".join(
            f"<a href='{src(n)}'>{html.escape(n)}</a>" for n in links) + "</p>")
    parts += [
        "<h2>Best gait per weight vector, beside the paper's Table 1</h2>",
        f"<p class='note'>{html.escape(_fx_note(reference))}</p>",
        _html_results_table(rows, clips),
        f"<p class='note'>{html.escape(_inconsistent_note())}</p>",
        "<h2>Genomes</h2>",
        _html_genome_table(rows),
    ]
    figs = [(f, cap) for f, cap in REPORT_FIGURES if (run_dir / f).is_file()]
    if figs:
        parts.append("<h2>Figures</h2><div class='figs'>")
        parts += [f"<figure><img src='{src(f)}' alt='{html.escape(cap, quote=True)}'>"
                  f"<figcaption>{html.escape(cap)}</figcaption></figure>" for f, cap in figs]
        parts.append("</div>")
    if video:
        parts.append("<h2>Gaits</h2>")
        parts.append(
            f"<p class='note'>Each weight vector's best gait re-simulated with MuJoCo C (same "
            f"model, timestep and targets as the run): the first {seconds:g} s of the gait "
            f"after the settle, {fps:g} frames/s, camera tracking the torso; floor squares are "
            "0.1 m. The objectives on the frames are the run's.</p>")
        parts += [f"<p class='note'>{html.escape(n)}</p>" for n in notes]
        if clips:
            parts.append("<div class='clips'>")
            for r in rows:
                rel = clips.get(r["name"])
                if rel is None:
                    continue
                cap = (f"{r['name']}: w = ({_fmt_weight(r['w_a'])}, {_fmt_weight(r['w_v'])}, "
                       f"{_fmt_weight(r['w_wsm'])}); vibration {_fixed(r['vibration'], 3)} g, "
                       f"velocity {_fixed(r['velocity'], 1)} mm/s, WSM {_fixed(r['wsm'], 1)} mm")
                parts.append(f"<figure id='gait-{html.escape(r['name'], quote=True)}'>"
                             f"{media(rel, r['name'] + ' gait')}"
                             f"<figcaption>{html.escape(cap)}</figcaption></figure>")
                if r["name"] in worst:
                    wrel, wcap = worst[r["name"]]
                    parts.append(f"<figure>{media(wrel, r['name'] + ' in its worst world')}"
                                 f"<figcaption>{html.escape(wcap)}</figcaption></figure>")
            parts.append("</div>")
    parts.append("</body></html>\n")
    out = run_dir / "report.html"
    tmp = run_dir / "report.html.part"
    tmp.write_text("\n".join(parts), encoding="utf-8")
    tmp.replace(out)
    return out
