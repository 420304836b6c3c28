"""The ``mjx-gait`` command (``python -m mjx_gait`` the same): one entry point, subcommands
run / evaluate / replay / report / steer / compare.

    mjx-gait run quick [--no-video]          # a shipped experiment by name, or a YAML path
    mjx-gait run --resume runs/quick-...     # continue (a finished run says so and exits)
    mjx-gait evaluate --genome 45,40,50,5,-5,15,11 --json
    mjx-gait replay runs/quick-... --name T2
    mjx-gait report runs/quick-...           # rewrite report.html from the run's files
    mjx-gait steer yaw --genome 30,30,40,10,-5,10,8   # closed loop (docs/closed-loop.md)
    mjx-gait compare                         # benchmarks/compare.py (a source checkout)

The parsers of run, evaluate, replay and report live here, and this module imports nothing
of the package but :mod:`mjx_gait.experiments` (no JAX, no MuJoCo; the commands are named by
string): ``--help`` and usage errors answer before the heavy imports, and the subcommand's
module is imported only once its arguments parse. ``python -m mjx_gait.run`` (``.evaluate``,
``.replay``) goes through :func:`module_main` for the same reason.
"""

from __future__ import annotations

import argparse
import importlib
import math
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


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def int_in(lo: int, hi: int, unit: str = ""):
    """argparse type: an integer in lo..hi (`unit` after the range in the message)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be {lo}..{hi}{unit}, got {v}")
        return v
    return parse


def _seconds(text: str) -> float:
    v = positive(text)
    if not 0.03 <= v <= 600:  # eval.seconds' bounds: one 30 ms sample .. 600 s
        raise argparse.ArgumentTypeError(f"must be in [0.03, 600] s, got {text!r}")
    return v


_size = int_in(16, 4096, " px")


def replay_parser(prog: str = "mjx-gait replay") -> argparse.ArgumentParser:
    """The parser of ``mjx-gait replay`` / ``python -m mjx_gait.replay``."""
    p = argparse.ArgumentParser(
        prog=prog,
        description="Re-simulate a gait with MuJoCo C and write a video (GIF or MP4 by the "
                    "extension) from a camera tracking the robot, objectives on the frames.")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a finished run directory")
    p.add_argument("--name", help="the result to replay, e.g. T2 (with RUN_DIR)")
    p.add_argument("--genome", help="or any genome: A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw "
                                    "(degrees x6, rad/s)")
    p.add_argument("--out", help="video file, .mp4, .gif or .webp (default: "
                                 "<name>_v<v>mm-s.mp4 in the current directory; .gif when no "
                                 "ffmpeg is found)")
    p.add_argument("--seconds", type=_seconds,
                   help="gait seconds after the 0.75 s settle (default: the run's eval.seconds;"
                        " 12 with --genome)")
    p.add_argument("--timestep-ms", type=positive,
                   help="physics step (ms) for --genome (default: the model's)")
    p.add_argument("--fps", type=positive, default=30.0, help="frames per second (default 30)")
    p.add_argument("--width", type=_size, default=640, help="frame width px (default 640)")
    p.add_argument("--height", type=_size, default=480, help="frame height px (default 480)")
    p.add_argument("--fast", action="store_true",
                   help="render about 3x faster: smaller shadow map, no antialiasing")
    p.add_argument("--no-settle", action="store_true",
                   help="start the video at the gait start, not at the initial stand")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.add_argument("--exact", action="store_true",
                   help="with RUN_DIR of an MJX/Warp run: re-run the run's evaluation of the "
                        "gait (a compile of minutes on a CPU; always done for MuJoCo C runs)")
    p.add_argument("--viewer", action="store_true",
                   help="play it in MuJoCo's interactive viewer instead (needs a display)")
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
    "replay": ("re-simulate a gait and write a video", "mjx_gait.replay:main", replay_parser),
    "report": ("rewrite a run's report.html", "mjx_gait.app.page:main", report_parser),
    "steer": ("closed-loop CPG: yaw vs steering, heading, path following, posture feedback, "
              "gait switching, a switch clip", "mjx_gait.app.steer:main", None),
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


def module_main(command: str) -> None:
    """``python -m mjx_gait.<command>`` (run, evaluate, replay): the command's fast parser on
    sys.argv (``--help`` and usage errors answer before JAX is imported), then the command's
    main in its module; exits with its status. The module calls this first thing when it runs
    as ``__main__``, so the rest of that copy never executes."""
    _, target, parser = COMMANDS[command]
    argv = sys.argv[1:]
    parser(prog=f"python -m mjx_gait.{command}").parse_args(argv)
    module, func = target.split(":")
    sys.exit(getattr(importlib.import_module(module), func)(argv) or 0)
