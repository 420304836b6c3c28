"""``report.html``: the results beside the paper's Table 1, the genomes, the figures and the
gait clips of a run directory, one self-contained page (no JavaScript, no external resources).
"""

import html
import json
import math
import pathlib
import sys
import time
from urllib.parse import quote

from PIL import features

from mjx_gait import config as config_lib
from mjx_gait.app import clips as clips_lib
from mjx_gait.app import figures as figures_lib
from mjx_gait.app import rundir
from mjx_gait.app.report import (_DASH, _MD_FORMAT, _UNIT_LABELS, _fixed, _fmt_weight, _fx_note,
                                 _inconsistent_note, _inconsistent_rows, _paper_cells)
from mjx_gait.app.rundir import RESULTS_HEADER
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
"""


def _row_cells(row: rundir.ResultRow) -> dict:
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


def write_html(run_dir, video: bool = True, seconds: float | None = None, *,
               fps: float = 10.0, width: int = 320, height: int = 240,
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
    rows = [_row_cells(r) for r in rundir.load_results(run_dir)]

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
