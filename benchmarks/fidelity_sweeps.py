"""What each fidelity change does to Table 1: one (reduced) paper sweep per rung of the ladder.

    python benchmarks/fidelity_sweeps.py [--population 12] [--generations 8] [--seconds 6]
                                         [--md runs/fidelity-sweeps/table.md] [--only NAME ...]

Each row of `fidelity_study.LADDER` (from the previous defaults, "before", one change at a time
up to the paper-faithful defaults, "paper") and its alternatives is run as the paper's sweep
(experiments/paper.yaml: the 19 weight vectors T1..T19, the paper's Tchebycheff) through the
Python API (`mjx_gait.run.run`) with a reduced budget, the MuJoCo C backend and the same seed,
into runs/fidelity-sweeps/<row>. Per row: Spearman rho of the 19 best objectives against the
paper's Table 1 and the median ratio ours / paper (`report.agreement`), rho(velocity, WSM) over
the rows, and which rows hold the lowest vibration, highest velocity, highest WSM (the paper:
T1, T2, T3). The reduced budget ranks the changes; the full 50-generation sweep of the defaults
is `python -m mjx_gait.run experiments/paper.yaml`.
"""

from __future__ import annotations

import argparse
import io
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fidelity_study import ALTERNATIVES, LADDER, _SECTION  # noqa: E402

from mjx_gait import config as config_lib  # noqa: E402
from mjx_gait import run  # noqa: E402
from mjx_gait.app import report, results  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def sweep(name: str, settings: dict, args) -> dict:
    """One reduced paper sweep with these settings; its agreement with Table 1."""
    overrides = [f"{_SECTION[k]}.{k}={v}" for k, v in settings.items()] + [
        f"ga.population={args.population}", f"ga.generations={args.generations}",
        f"eval.seconds={args.seconds}", "physics.backend=mujoco"]
    cfg = config_lib.load(ROOT / "experiments" / "paper.yaml", overrides)
    out = Path(args.out) / slug(name)
    if (out / "results.csv").exists():  # finished earlier: reuse it
        rows = {r.name: r for r in results.load_results(out)}
        names = cfg.weight_names()
        objectives = np.array([rows[n].objectives for n in names])
        seconds = float("nan")
    else:
        t0 = time.perf_counter()
        result = run.run(cfg, out, resume=(out / "checkpoint.npz").exists(), video=False,
                         log=io.StringIO(), progress_fn=lambda done, m: print(
                             f"  {name}: generation {done}/{cfg.ga.generations}",
                             file=sys.stderr, flush=True))
        names, objectives, seconds = result.names, result.objectives, time.perf_counter() - t0
    a = report.agreement(names, objectives)
    v, w = objectives[:, 1], objectives[:, 2]
    return {
        "name": name, "settings": settings, "seconds": seconds,
        **{f"rho_{k}": a[k]["spearman"] for k in ("vibration", "velocity", "wsm")},
        **{f"ratio_{k}": a[k]["median_ratio"] for k in ("vibration", "velocity", "wsm")},
        "rho_v_wsm": report.spearman(v, w),
        "lowest_vibration": names[int(np.nanargmin(objectives[:, 0]))],
        "highest_velocity": names[int(np.nanargmax(v))],
        "highest_wsm": names[int(np.nanargmax(w))],
        "T2": [float(x) for x in objectives[names.index("T2")]],
    }


def table(rows: list[dict], args) -> str:
    head = ("| setting | rho vib | rho vel | rho WSM | ratio vib | ratio vel | ratio WSM | "
            "rho(v, WSM) rows | lowest vib / top v / top WSM | T2 vib g, v mm/s, WSM mm |")
    lines = [f"Reduced paper sweeps (19 weight vectors x population {args.population}, "
             f"{args.generations} generations, {args.seconds:g} s gaits, MuJoCo C, seed 0); "
             "rho: Spearman vs Table 1, ratio: median ours / paper; the paper: rho(v, WSM) "
             "-0.92, lowest vibration T1, top velocity T2, top WSM T3.", "", head,
             "|" + "---|" * 10]
    for r in rows:
        t2 = r["T2"]
        lines.append(
            f"| {r['name']} | {r['rho_vibration']:.2f} | {r['rho_velocity']:.2f} | "
            f"{r['rho_wsm']:.2f} | {r['ratio_vibration']:.2f} | {r['ratio_velocity']:.2f} | "
            f"{r['ratio_wsm']:.2f} | {r['rho_v_wsm']:.2f} | {r['lowest_vibration']} / "
            f"{r['highest_velocity']} / {r['highest_wsm']} | {t2[0]:.3f}, {t2[1]:.1f}, "
            f"{t2[2]:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--population", type=int, default=12, help="per weight vector")
    p.add_argument("--generations", type=int, default=8)
    p.add_argument("--seconds", type=float, default=6.0, help="gait duration (s)")
    p.add_argument("--out", default="runs/fidelity-sweeps", help="run directories go here")
    p.add_argument("--only", nargs="*", help="row names (default: all)")
    p.add_argument("--md", help="write the table here")
    args = p.parse_args(argv)
    rows = []
    for name, settings in LADDER + ALTERNATIVES:
        if args.only and name not in args.only:
            continue
        print(f"{name}: {settings}", file=sys.stderr, flush=True)
        rows.append(sweep(name, settings, args))
        print(table(rows[-1:], args).splitlines()[-1], file=sys.stderr, flush=True)
    text = table(rows, args)
    print(text)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "rows.json").write_text(json.dumps(rows, indent=2) + "\n")
    if args.md:
        Path(args.md).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
