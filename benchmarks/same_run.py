"""Are two run directories the same run? Byte-compares what a run computes, ignoring the clock.

    python benchmarks/same_run.py runs/before runs/after

Compared: results.csv, results_seeds.csv, results.md, hypervolume.json, checkpoint.npz,
evaluated.npz, config.yaml, the figures (byte for byte); history.jsonl line by line without
its wall-clock "seconds"; run.json without "started". Not compared: report.html (it names the
directory and the time). Exit status 0 if all agree, 1 if not (each difference printed).
Used to check that a refactor changes no result (README, "Layout").
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

BYTES = ("results.csv", "results_seeds.csv", "results.md", "hypervolume.json",
         "checkpoint.npz", "evaluated.npz", "config.yaml", "fig2a.png", "fig2b.png", "fig2c.png",
         "fig3.png", "convergence.png")


def _json_lines(path: Path, drop: str) -> list:
    return [{k: v for k, v in json.loads(line).items() if k != drop}
            for line in path.read_text().splitlines() if line]


def compare(a: Path, b: Path) -> list[str]:
    diffs = []
    for name in BYTES:
        fa, fb = a / name, b / name
        if fa.exists() != fb.exists():
            diffs.append(f"{name}: only in {a if fa.exists() else b}")
        elif fa.exists() and fa.read_bytes() != fb.read_bytes():
            diffs.append(f"{name}: differs")
    if _json_lines(a / "history.jsonl", "seconds") != _json_lines(b / "history.jsonl", "seconds"):
        diffs.append("history.jsonl: differs (beyond the seconds column)")
    info = [{k: v for k, v in json.loads((d / "run.json").read_text()).items() if k != "started"}
            for d in (a, b)]
    if info[0] != info[1]:
        diffs.append(f"run.json: differs ({ {k for k in info[0] if info[0][k] != info[1].get(k)} })")
    return diffs


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or not all((Path(p) / "results.csv").is_file() for p in args):
        print("usage: python benchmarks/same_run.py RUN_DIR_A RUN_DIR_B (finished runs)",
              file=sys.stderr)
        return 2
    diffs = compare(Path(args[0]), Path(args[1]))
    for d in diffs:
        print(d)
    print("same run" if not diffs else f"{len(diffs)} difference(s)")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
