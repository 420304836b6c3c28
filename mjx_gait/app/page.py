"""``report.html``: the results beside the paper's Table 1, the agreement with the paper, the
hypervolume, the genomes, the figures, the gait clips and an interactive objective-space view
(inline SVG and a few lines of vanilla JavaScript) of a run directory: one offline page, no
external resources.
"""

import html
import json
import math
import pathlib
import sys
import time
from urllib.parse import quote

import numpy as np
from PIL import features

from mjx_gait import config as config_lib
from mjx_gait.app import clips as clips_lib
from mjx_gait.app import figures as figures_lib
from mjx_gait.app import results, safeio, space
from mjx_gait.app.report import (_DASH, _MD_FORMAT, _UNIT_LABELS, AGREEMENT_HEADER,
                                 AGREEMENT_NOTE, _fixed, _fmt_weight, _fx_note,
                                 _inconsistent_note, _inconsistent_rows, _paper_cells,
                                 agreement_rows, hypervolume_lines)
from mjx_gait.app.results import RESULTS_HEADER
from mjx_gait.opt.scalarize import OBJECTIVES, PAPER_REFERENCE
from mjx_gait.sim.genome import GENES
from mjx_gait.sim.genome import UNITS as GENE_UNITS

REPORT_FIGURES = (
    *((f"{stem}.png", title) for stem, (_, _, title) in figures_lib.FIGURES.items()),
    ("convergence.png", figures_lib.CONVERGENCE_CAPTION),
)
"""Images the HTML report shows, when the run directory has them, with their captions."""

REPORT_LINKS = ("results.md", "results.csv", "results_seeds.csv", "config.yaml", "run.json",
                "history.jsonl")
"""Files the HTML report links to, when present."""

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
.figs figure { width: 560px; } .clips figure { width: 480px; }
.clips figure img { width: 480px; }
figcaption { font-size: 0.8em; color: #444; }
#space { max-width: 100%; height: auto; } #space .frame { fill: #fafafa; stroke: #bbb; }
#space .ttl { font-size: 12px; font-weight: 600; } #space .lbl { font-size: 11px; }
#space .tick { font-size: 10px; fill: #555; } #space .pt { cursor: pointer; }
#space .pt.on { stroke: #000; stroke-width: 2.5; } #sel img { width: 480px; }
"""


def _row_cells(row: results.ResultRow) -> dict:
    """A results.csv row as {column: value} (the columns of :data:`RESULTS_HEADER`)."""
    values = (*row.weights, *row.objectives, row.fx, *row.genome)
    return {"name": row.name, **dict(zip(RESULTS_HEADER[1:], map(float, values)))}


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



def _html_agreement(rows) -> list[str]:
    """results.md's "Agreement with the paper" section as HTML (nothing under 3 paper rows)."""
    n, table = agreement_rows([r["name"] for r in rows],
                              np.array([[r[k] for k in OBJECTIVES] for r in rows]).reshape(-1, 3))
    if not n:
        return []
    head = "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in AGREEMENT_HEADER) + "</tr>"
    body = ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
            for row in table]
    return ["<h2>Agreement with the paper</h2>",
            f"<p class='note'>Over the {n} rows that are the paper's: "
            f"{html.escape(AGREEMENT_NOTE)}</p>",
            "<table>\n" + head + "\n" + "\n".join(body) + "\n</table>"]


def _html_hypervolume(run_dir) -> list[str]:
    """results.md's "Hypervolume" section from ``hypervolume.json`` (nothing without it)."""
    path = pathlib.Path(run_dir) / "hypervolume.json"
    try:
        hv = json.loads(path.read_text())
        note, items = hypervolume_lines(hv)
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return ["<h2>Hypervolume</h2>", f"<p class='note'>{html.escape(note)}</p>",
            "<ul>" + "".join(f"<li>{html.escape(i)}</li>" for i in items) + "</ul>"]


def _html_md_section(run_dir, heading: str) -> list[str]:
    """A "## heading" section of ``results.md`` (paragraphs and one table, as
    :mod:`mjx_gait.app.report` writes them) as HTML; nothing if absent."""
    path = pathlib.Path(run_dir) / "results.md"
    text = path.read_text(encoding="utf-8") if path.is_file() else ""
    start = text.find(f"\n## {heading}\n")
    if start < 0:
        return []
    body = text[start + len(heading) + 5:]
    body = body[:body.find("\n## ")] if "\n## " in body else body
    out, table = [f"<h2>{html.escape(heading)}</h2>"], []
    for line in body.splitlines() + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                tag = "th" if not table else "td"
                table.append("<tr>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>"
                                              for c in cells) + "</tr>")
            continue
        if table:
            out.append("<table>\n" + "\n".join(table) + "\n</table>")
            table = []
        if line.strip():
            out.append(f"<p class='note'>{html.escape(line.strip())}</p>")
    return out


def write_html(run_dir, video: bool = True, seconds: float | None = None, *,
               fps: float = 10.0, width: int = 320, height: int = 240,
               video_format: str | None = None, log=None) -> pathlib.Path:
    """Writes ``run_dir/report.html``: the results beside the paper's, the plots and the gaits.

    The page is self-contained apart from files of the run directory, which it references by
    relative paths (so it can be moved or opened offline with the directory): the results
    table in Table-1 form with the paper's numbers beside ours (from ``results.csv`` and
    :func:`mjx_gait.opt.scalarize.paper_table`), the agreement with the paper, results.md's
    "Over seeds" section, the hypervolume (``hypervolume.json``), the objective-space view
    (inline SVG; hovering or clicking a point names its gait and plays its clip; ``#select=T2``
    in the URL clicks T2 on load), the genomes, the figures of
    :data:`REPORT_FIGURES` that exist, links to :data:`REPORT_LINKS` that exist and, with
    ``video``, one clip per weight vector of its best gait re-simulated with MuJoCo C
    (:mod:`mjx_gait.replay`) in ``run_dir/videos/<name>.webp`` (or ``.gif``, ``.mp4``),
    rewritten on every call. Its only script is inline; no external resources. If no clip can be
    rendered (e.g. no offscreen OpenGL), the page says why and is still written.

    Args:
      run_dir: a run directory with ``results.csv`` (``config.yaml`` gives the timestep).
      video: render the clips.
      seconds: clip length (s of gait, after the 0.75 s settle, which is simulated but not
        shown); None: :data:`mjx_gait.app.clips.CLIP_SECONDS` (4 s).
      fps: clip frames per second (10: a crawl gait's cycle is >= 1 s, and a clip costs ~2/3
        of one at 15).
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
    seconds = clips_lib.CLIP_SECONDS if seconds is None else float(seconds)
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds}")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    if video_format is None:
        video_format = "webp" if features.check("webp") else "gif"
    if video_format not in ("webp", "gif", "mp4"):
        raise ValueError(f"video_format must be 'webp', 'gif' or 'mp4', got {video_format!r}")
    rows = [_row_cells(r) for r in results.load_results(run_dir)]

    clips, worst, notes = {}, {}, []
    if video:
        t0 = time.perf_counter()
        clips, worst, notes = clips_lib.render_clips(run_dir, rows, seconds, fps, width, height,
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

    def caption(r):
        return (f"{r['name']}: w = ({_fmt_weight(r['w_a'])}, {_fmt_weight(r['w_v'])}, "
                f"{_fmt_weight(r['w_wsm'])}); vibration {_fixed(r['vibration'], 3)} g, "
                f"velocity {_fixed(r['velocity'], 1)} mm/s, WSM {_fixed(r['wsm'], 1)} mm")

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
        space.objective_space(rows, clips, {r["name"]: caption(r) for r in rows}),
        "<h2>Best gait per weight vector, beside the paper's Table 1</h2>",
        f"<p class='note'>{html.escape(_fx_note(reference))}</p>",
        _html_results_table(rows, clips),
        f"<p class='note'>{html.escape(_inconsistent_note())}</p>",
        *_html_agreement(rows),
        *_html_md_section(run_dir, "Over seeds"),
        *_html_hypervolume(run_dir),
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
                cap = caption(r)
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
    safeio.atomic_write(out, "\n".join(parts))
    return out


def main(argv=None) -> int:
    """``mjx-gait report RUN_DIR [--no-video]``: rewrites the run's report.html (exit 2 when
    RUN_DIR has no results.csv)."""
    from mjx_gait import cli

    args = cli.report_parser().parse_args(argv)
    run_dir = pathlib.Path(args.run_dir)
    if not (run_dir / "results.csv").is_file():
        print(f"error: {run_dir}: no results.csv: not a finished run directory", file=sys.stderr)
        return 2
    print(f"{write_html(run_dir, video=not args.no_video)} written", file=sys.stderr)
    return 0
