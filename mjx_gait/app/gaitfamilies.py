"""The outputs of a multi-gait run (``cpg.gait`` a list): which gait wins per weight vector.

A run with G gaits holds G x S (gait-major) best individuals per weight vector
(:func:`mjx_gait.opt.optimizer.per_gait`). :func:`write` adds, after the usual outputs:

* a ``gait`` column to ``results.csv`` (the winning gait of each row; single-gait runs keep the
  file unchanged);
* a "Gait families" section to ``results.md`` (and report.html): per weight vector each gait's
  best f(x) over its seeds, the winner, its margin over the runner-up, and the winner's
  objectives beside the crawl's (or the first listed gait's); it replaces the "Over seeds"
  section, whose means would mix gaits;
* ``gaits.png``: velocity vs WSM of every gait's best per weight vector, one colour per gait.
"""

from __future__ import annotations

import csv
import html
import io
import pathlib

import numpy as np
from matplotlib.figure import Figure

from mjx_gait.app import figures, page, report, safeio
from mjx_gait.opt.algorithm import FALL_PENALTY

HEADING = "Gait families"
FIGURE = "gaits.png"
FIGURE_CAPTION = "Velocity vs WSM of each gait's best per weight vector (x: fell)"


class PerGait:
    """Each gait's best over its seeds, per weight vector: fx (G, W), objectives (G, W, 3),
    fell (G, W) bool; winner (W,) the gait index of the overall best (lowest effective
    fitness; the run's results.csv row)."""

    def __init__(self, fitness, fx, objectives, num_g):
        fitness = np.asarray(fitness)
        num_w = fitness.shape[1]
        split = lambda a: np.asarray(a).reshape(num_g, -1, num_w, *np.shape(a)[2:])  # noqa: E731
        s = np.argmin(split(fitness), axis=1)  # (G, W): each gait's best seed
        gi, wi = np.arange(num_g)[:, None], np.arange(num_w)[None, :]
        self.effective = split(fitness)[gi, s, wi]  # (G, W), fall penalty included
        self.fx, self.objectives = split(fx)[gi, s, wi], split(objectives)[gi, s, wi]
        self.fell = self.effective >= FALL_PENALTY
        self.winner = np.argmin(self.effective, axis=0)


def seed_labels(gaits, num_s) -> list[str]:
    """``results_seeds.csv``'s seed labels of the G x S runs: "gait/seed"."""
    return [f"{g}/{s}" for g in gaits for s in range(num_s)]


def write(run_dir, names, gaits, best) -> PerGait:
    """The multi-gait outputs (module docstring) from the carry's Best (G S, W, ...)."""
    run_dir = pathlib.Path(run_dir)
    per = PerGait(best.fitness, best.fx, best.objectives, len(gaits))
    _add_csv_column(run_dir / "results.csv", [gaits[g] for g in per.winner])
    _write_md(run_dir / "results.md", names, gaits, per)
    plot(run_dir / FIGURE, names, gaits, per)
    return per


def _add_csv_column(path, values):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(rows[0] + ["gait"])
    writer.writerows(r + [v] for r, v in zip(rows[1:], values))
    safeio.atomic_write(path, buf.getvalue())


def _cell(fx, fell):
    return "fell" if fell else report._MD_FORMAT["fx"](fx)


def _write_md(path, names, gaits, per):
    base = gaits.index("crawl") if "crawl" in gaits else 0
    rows = []
    for w, name in enumerate(names):
        g = per.winner[w]
        eff = per.effective[:, w]
        others = np.delete(eff, g)
        margin = others.min() - eff[g]
        won = f"{margin:.4g}" if np.isfinite(margin) and margin < FALL_PENALTY / 2 else "—"
        obj = lambda k: " / ".join(  # noqa: E731
            report._MD_FORMAT[key](per.objectives[k, w, i])
            for i, key in enumerate(("vibration", "velocity", "wsm")))
        rows.append([name, gaits[g], won, *(_cell(per.fx[k, w], per.fell[k, w])
                                            for k in range(len(gaits))),
                     obj(g), obj(base)])
    header = ["T", "winner", "margin f(x)", *(f"f(x) {g}" for g in gaits),
              "winner vib / vel / WSM", f"{gaits[base]} vib / vel / WSM"]
    wins = {g: int(np.sum(per.winner == k)) for k, g in enumerate(gaits)}
    section = [
        f"## {HEADING}",
        "",
        f"Each gait's best f(x) over its seeds per weight vector (lowest wins; 'fell': its best "
        f"fell). Margin: the runner-up's f(x) minus the winner's. Objectives in g, mm/s, mm. "
        f"Wins: {', '.join(f'{g} {n}' for g, n in wins.items())}.",
        "",
        report._md_table(header, rows),
        "",
    ]
    text = path.read_text(encoding="utf-8") if path.is_file() else "# Results\n"
    cut = text.find("\n" + report._SEEDS_HEADING)  # its means would mix the gaits
    if cut >= 0:
        text = text[:cut + 1]
    safeio.atomic_write(path, text.rstrip("\n") + "\n\n" + "\n".join(section))


def plot(path, names, gaits, per):
    """``gaits.png``: velocity (mm/s) vs WSM (mm), each gait's best per weight vector."""
    fig = Figure(figsize=(6.4, 4.8))
    ax = fig.add_subplot()
    for k, (g, colour) in enumerate(zip(gaits, figures._colours(len(gaits)))):
        v, s = per.objectives[k, :, 1], per.objectives[k, :, 2]
        up = ~per.fell[k]
        ax.scatter(s[up], v[up], color=colour, label=g, s=22)
        ax.scatter(s[~up], v[~up], color=colour, marker="x", s=22)
    ax.set_xlabel("WSM (mm)")
    ax.set_ylabel("velocity (mm/s)")
    ax.set_title(FIGURE_CAPTION, fontsize=9)
    ax.legend(fontsize=8)
    figures._save(fig, path)


def add_to_html(run_dir) -> None:
    """Puts the "Gait families" section of results.md and gaits.png into report.html, before
    its genome table (report.html is written by :mod:`mjx_gait.app.page`)."""
    run_dir = pathlib.Path(run_dir)
    out = run_dir / "report.html"
    text = out.read_text(encoding="utf-8")
    mark = "<h2>Genomes</h2>"
    if mark not in text:
        return
    section = page._html_md_section(run_dir, HEADING)
    if (run_dir / FIGURE).is_file():
        section.append(f"<figure><img src='{FIGURE}' alt='{html.escape(FIGURE_CAPTION)}'>"
                       f"<figcaption>{html.escape(FIGURE_CAPTION)}</figcaption></figure>")
    safeio.atomic_write(out, text.replace(mark, "\n".join(section) + "\n" + mark, 1))
