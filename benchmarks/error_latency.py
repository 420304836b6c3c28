"""How long `mjx-gait` takes to refuse bad input, and what it imported first (issue 43).

Each case runs the command line's `main` in a fresh interpreter (a new process per repeat, as
a user's shell does) with a checkout on PYTHONPATH, and reports the median wall time, the exit
status and which of jax, mujoco, matplotlib were imported before the error:

    python benchmarks/error_latency.py                        # this checkout
    python benchmarks/error_latency.py --checkout /work/main  # another one ("before")
    python benchmarks/error_latency.py --repeat 5 --json out.json

Numbers in docs/benchmarks.md#bad-input-latency.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("jax", "mujoco", "matplotlib")
_PROBE = ("import sys\n"
          "from mjx_gait import cli\n"
          "status = cli.main(sys.argv[1:])\n"
          f"print(status, *[m for m in {HEAVY!r} if m in sys.modules])\n")

#: (name, argv): each is bad input, refused with one line and exit 2.
CASES = (
    ("run: unknown config key", ["run", "quick", "--set", "ga.populaton=5"]),
    ("run: bad value type", ["run", "quick", "--set", "eval.seconds=fast"]),
    ("run: config file not found", ["run", "no_such.yaml"]),
    ("run: malformed robot.yaml", ["run", "quick", "--set", "robot=bad_robot.yaml"]),
    ("run: --out is a file", ["run", "quick", "--out", "a_file"]),
    ("run: --out is not empty", ["run", "quick", "--out", "a_run"]),
    ("run --resume: no run directory", ["run", "--resume", "no_such_run"]),
    ("evaluate: bad genome", ["evaluate", "--genome", "45,40,50"]),
    ("replay: no run directory", ["replay", "no_such_run", "--name", "T2"]),
    ("report: no run directory", ["report", "no_such_run"]),
)


def measure(checkout: Path, argv: list[str], repeat: int, cwd: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    times, last = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        last = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True,
                              text=True, cwd=cwd, env=env)
        times.append(time.perf_counter() - t)
    out = last.stdout.split()
    err = last.stderr.strip().splitlines()
    return {"seconds": statistics.median(times), "min_s": min(times),
            "status": int(out[0]) if out and out[0].isdigit() else last.returncode,
            "imported": out[1:], "error": err[-1] if err else ""}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkout", type=Path, default=ROOT,
                   help="the source tree to time (default: this one)")
    p.add_argument("--repeat", type=int, default=3, help="processes per case (median)")
    p.add_argument("--json", type=Path, help="also write the results here")
    args = p.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cwd = Path(tmp)
        (cwd / "bad_robot.yaml").write_text("name: dog\njoints: a: b\n")
        (cwd / "a_file").write_text("not a directory\n")
        (cwd / "a_run").mkdir()
        (cwd / "a_run" / "config.yaml").write_text("name: kept\n")
        for name, case in CASES:
            r = measure(args.checkout.resolve(), case, args.repeat, cwd)
            rows.append({"case": name, "argv": case, **r})
            print(f"{name:34s} {r['seconds']:6.2f} s  exit {r['status']}  "
                  f"imported: {','.join(r['imported']) or '-':24s} {r['error'][:90]}",
                  flush=True)
    if args.json:
        args.json.write_text(json.dumps({"checkout": str(args.checkout), "repeat": args.repeat,
                                         "cases": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
