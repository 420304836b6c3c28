"""The ``mjx-gait`` command (``python -m mjx_gait`` the same): one entry point, subcommands
run / evaluate / replay / report / compare.

    mjx-gait run quick [--no-video]          # a shipped experiment by name, or a YAML path
    mjx-gait run --resume runs/quick-...     # continue (a finished run says so and exits)
    mjx-gait evaluate --genome 45,40,50,5,-5,15,11 --json
    mjx-gait replay runs/quick-... --name T2
    mjx-gait report runs/quick-...           # rewrite report.html from the run's files
    mjx-gait compare                         # benchmarks/compare.py (a source checkout)

The parsers of run, evaluate and report live here, and this module imports nothing of the
package but :mod:`mjx_gait.experiments` (no JAX, no MuJoCo; the commands are named by string):
``--help`` and usage errors answer before the heavy imports, and the subcommand's module is
imported only once its arguments parse.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

from mjx_gait import experiments

#: Physics backends (`mjx_gait.sim.physics.BACKENDS`; tests/test_cli.py checks they agree).
BACKENDS = ("auto", "mjx", "warp", "mujoco")
#: Registered optimisers (`mjx_gait.opt.optimizer.REGISTRY`; checked by the same test).
ALGORITHMS = ("tchebycheff_ga", "nsga2", "moead", "cmaes", "random")


def run_parser(prog: str = "mjx-gait run") -> argparse.ArgumentParser:
    """The parser of ``mjx-gait run`` / ``python -m mjx_gait.run``."""
    p = argparse.ArgumentParser(
        prog=prog,
        description="Optimise the ERS-7 crawl gait on Tchebycheff weight vectors "
                    f"(algorithm: {', '.join(ALGORITHMS)}).")
    p.add_argument("config", nargs="?",
                   help="a YAML config file, or a shipped experiment by name: "
                        + ", ".join(experiments.names()))
    p.add_argument("--out", help="run directory (default runs/<name>-<timestamp>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key at any depth, value parsed as YAML "
                        "(e.g. ga.generations=5, eval.randomize.friction=[0.5,1])")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument("--rerender", action="store_true",
                   help="with --resume of a finished run: rewrite its outputs and clips")
    p.add_argument("--no-video", action="store_true",
                   help="skip rendering the gait clips of report.html")
    return p


def evaluate_parser(prog: str = "mjx-gait evaluate") -> argparse.ArgumentParser:
    """The parser of ``mjx-gait evaluate`` / ``python -m mjx_gait.evaluate``."""
    p = argparse.ArgumentParser(
        prog=prog,
        description="Evaluate one CPG genome on the simulated ERS-7 and print its objectives.")
    p.add_argument("--genome", required=True,
                   help="A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw (degrees x6, rad/s)")
    p.add_argument("--seconds", type=float, default=12.0, help="gait duration (s), default 12")
    p.add_argument("--backend", default="auto", choices=BACKENDS,
                   help="physics: auto (Warp or MJX on a GPU, MuJoCo C on a CPU), mjx, warp or mujoco")
    p.add_argument("--weights", metavar="W_A,W_V,W_WSM",
                   help="also print f(x), the Tchebycheff value for this weight vector "
                        "(reference F = (0, -150, -65))")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: every measure, its unit, f(x) if --weights")
    return p


def report_parser(prog: str = "mjx-gait report") -> argparse.ArgumentParser:
    """The parser of ``mjx-gait report``."""
    p = argparse.ArgumentParser(
        prog=prog, description="Rewrite a finished run's report.html (and its clips) from the "
                               "files of its directory.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished run directory")
    p.add_argument("--no-video", action="store_true", help="skip rendering the gait clips")
    return p


def _compare_main(argv: Sequence[str]) -> int:
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "compare.py"
    if not script.is_file():
        print("error: compare: needs a source checkout (benchmarks/compare.py not found "
              f"beside {Path(__file__).resolve().parent})", file=sys.stderr)
        return 2
    sys.path.insert(0, str(script.parent))
    return importlib.import_module("compare").main(list(argv)) or 0


#: subcommand -> (one-line help, the module whose main runs it, a fast parser or None).
COMMANDS = {
    "run": ("optimise the gait (a shipped experiment or a YAML config)", "mjx_gait.run:main",
            run_parser),
    "evaluate": ("score one genome", "mjx_gait.evaluate:_main", evaluate_parser),
    "replay": ("re-simulate a gait and write a video", "mjx_gait.replay:main", None),
    "report": ("rewrite a run's report.html", "mjx_gait.app.page:main", report_parser),
    "compare": ("compare the optimisers (benchmarks/compare.py; needs the [compare] extra)",
                "mjx_gait.cli:_compare_main", None),
}


def _top_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mjx-gait",
        description="Multiobjective GA tuning of a CPG crawl gait for the Sony AIBO ERS-7 in "
                    "MuJoCo MJX. `mjx-gait COMMAND --help` for a command's options.",
        epilog="shipped experiments: " + ", ".join(experiments.names()))
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name, (text, _, _) in COMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``mjx-gait``; returns the exit status (2 for bad usage)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    top = _top_parser()
    if not argv or argv[0] in ("-h", "--help"):
        top.print_help()
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        top.error(f"unknown command {command!r} (choose from {', '.join(COMMANDS)})")
    _, target, parser = COMMANDS[command]
    if parser is not None:
        parser().parse_args(rest)  # --help and usage errors before the heavy imports
    module, func = target.split(":")
    return getattr(importlib.import_module(module), func)(rest) or 0
