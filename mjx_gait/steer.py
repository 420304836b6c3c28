"""``mjx-gait steer DEMO`` (``python -m mjx_gait.steer DEMO`` the same): the closed-loop demos
and studies of `mjx_gait/loop/` from the command line (MuJoCo C, `loop/simulator.py`):

    mjx-gait steer yaw      [--genome G] [--steer=-1,-0.5,0,0.5,1] [--gain 0.5]
                            [--gait crawl|walk|trot|pace|bound]
    mjx-gait steer heading  [--genome G] [--heading-deg 45] [--kp 0.05] [--ki 0.005]
    mjx-gait steer path     [--genome G] [--side-mm 2000] [--kp 0.05] [--ki 0.005]
                            [--seconds 200] [--png runs/path.png]
    mjx-gait steer feedback [--genome G] [--roll-gains 0,0.25,0.5,1] [--pitch-gain 0]
                            [--paw-heights 0,0.5,1]
    mjx-gait steer switch   [--gaits G1;G2] [--worlds 64] [--roughness-mm 35]
                            [--up-deg 12] [--down-deg 3]
    mjx-gait steer switch-clip --out runs/switch.webp [--world 0] [the switch options]
                            [--fps 15] [--width 320] [--height 240]
    mjx-gait steer evolve   [--gaits G1;G2;...] [--gaits-from RUN] [--algorithm nsga2]
                            [--population 24] [--generations 15] [--train-worlds 12]
                            [--test-worlds 64] [--out runs/evolve]
    mjx-gait steer evolve-clip --supervisor runs/evolve/supervisor.json --out runs/evo.webp
                            [--world 0] [--png runs/evo.png]
    mjx-gait steer cost     [--n 32] [--seconds 4]
    mjx-gait steer families [--genome G] [--families crawl,trot,crawl] [--segment-s 4,6,6]
                            [--w-sw 8,11] [--tau-s 0.5] [--relock-gains 1,4] [--relock-s 1.5]
                            [--tol 0.05] [--png runs/families.png] [--clip runs/families.webp]
                            [--fps 15] [--width 320] [--height 240]
    mjx-gait steer turn     [--family crawl,walk,trot] [--speed-mm-s 50] [--population 16]
                            [--generations 10] [--seconds 6] [--curvature]
                            [--choose rate|radius] [--out runs/turning.json]
    mjx-gait steer course   [--course square|waypoints] [--turning runs/turning.json]
                            [--run both|before|after] [--png runs/course.png] [--profile]
                            [--clip runs/course.webp --family F] [--fps 5]

Each demo's options are its record of `loop/options.py` (the parser below is generated from
them): the record's defaults, then ``--config FILE.yaml`` (a mapping of its fields), then
``--set key=value`` (the value parsed as YAML), then the command line's options, each through
the field's own check. The study is a function of that record (:data:`STUDIES`) and returns
the rows or the dict ``--json FILE`` writes.

Units: yaw rate deg/s (positive = counter-clockwise seen from above = a left turn), speeds
mm/s, distances and cross-track error mm, times s, vibration g, WSM mm. Bad input: one line
and exit 2 (argparse's usage line before it), also for a missing offscreen OpenGL or ffmpeg
(switch-clip), before the physics; nothing is overwritten without --force.
"""

from __future__ import annotations

# ruff: noqa: E402
# (the module run as __main__ parses first, then runs main in the module imported anew)
if __name__ == "__main__":  # python -m mjx_gait.steer: --help and usage errors before the rest
    from mjx_gait import steer as _steer
    from mjx_gait.app import entry
    entry.module_main("mjx_gait.steer:main", _steer.parser)

import argparse
import dataclasses
import importlib
import json
import sys
from pathlib import Path

from mjx_gait.loop import options as loop_options
from mjx_gait.sim import checks, records

#: demo -> the study it runs, "module:function" of `mjx_gait/loop/` (imported once its
#: options parse): a function of the demo's record (and `log`, where its lines go: print)
#: returning what --json writes.
STUDIES = {
    "yaw": "demos:yaw", "heading": "demos:heading", "path": "demos:path",
    "feedback": "demos:feedback", "cost": "demos:cost", "switch": "switching:study",
    "switch-clip": "switchclip:clip", "evolve": "evolve:evolve",
    "evolve-clip": "evolveclip:clip", "families": "families:study", "turn": "turning:turn",
    "course": "course:study",
}


def parser(prog: str = "mjx-gait steer") -> argparse.ArgumentParser:
    """The parser of ``mjx-gait steer``: one sub-parser per demo of `loop/options.DEMOS`, its
    options generated from the demo's record (`sim/records.add_arguments`); an option not
    given is absent from the namespace (the record's default, or --config's, applies)."""
    p = argparse.ArgumentParser(
        prog=prog, description="Closed-loop CPG demos and studies on MuJoCo C "
        "(docs/closed-loop.md). Units: yaw rate deg/s (positive = a left turn), speeds mm/s, "
        "distances mm, times s, vibration g, WSM mm. `%(prog)s DEMO --help` for a demo's "
        "options.")
    p.add_argument("--json", metavar="FILE", help="also write the results to this JSON file")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="DEMO",
                           help="the demo (`DEMO --help` for its options)")
    for name, (text, record) in loop_options.DEMOS.items():
        q = sub.add_parser(name, help=text, description=text[0].upper() + text[1:] + ".")
        q.add_argument("--config", metavar="FILE.yaml",
                       help="this demo's options as a YAML mapping (keys: the long options "
                            "without '--', '-' or '_'); --set and options on the command "
                            "line win")
        q.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="KEY=VALUE", help="one option, the value parsed as YAML "
                       "(e.g. --set gaits=[[45,40,50,5,-5,15,11],[30,30,40,10,-5,10,8]])")
        records.add_arguments(q, record)
    return p


def _read_config(path) -> dict:
    """The mapping of a --config file; ValueError (one line, the file named)."""
    if not Path(path).is_file():
        raise ValueError(f"--config: {path}: no such file")
    try:
        raw = checks.read_yaml(path, error=ValueError)
    except ValueError as e:
        raise ValueError(f"--config: {e}") from None
    return {} if raw is None else raw


def options(args: argparse.Namespace, record):
    """The demo's record from its parsed arguments: the defaults, then --config's file, then
    --set, then the options given on the command line (and the top-level --force).

    Raises:
      records.OptionError: one line naming the file or --set and the key.
    """
    raw = {}
    if args.config:
        file = _read_config(args.config)
        records.build(record, file, where=f"--config: {args.config}")  # its own errors first
        raw.update(file)
    for item in args.overrides:
        key, eq, text = item.partition("=")
        if not eq:
            raise records.OptionError(f"--set {item}: expected key=value")
        try:
            value = checks.yaml_load(text)
        except Exception:  # noqa: BLE001 - a YAML error, said in one line
            raise records.OptionError(f"--set {key}: value {text!r} is not valid YAML") from None
        records.build(record, {key: value}, where="--set")
        raw[key.strip().replace("-", "_")] = value
    names = {f.name for f in dataclasses.fields(record)}
    raw.update({k: v for k, v in vars(args).items() if k in names})
    if args.force and "force" in names:
        raw["force"] = True
    return records.build(record, raw)


def _check_out(path, force):
    if path and Path(path).exists() and not force:
        raise FileExistsError(f"{path}: exists (use --force to overwrite)")
    if path and not Path(path).parent.is_dir():
        raise FileNotFoundError(f"{path}: its directory does not exist")


def _check_files(cmd: str, opts, args) -> None:
    """The outputs checked before any work: --json, --png (not overwritten without --force,
    their directory there), --clip's directory; `turn`'s result file; `evolve`'s directory."""
    force = args.force or getattr(opts, "force", False)
    _check_out(args.json, force)
    _check_out(getattr(opts, "png", None), force)
    if getattr(opts, "clip", None) and not Path(opts.clip).parent.is_dir():
        raise FileNotFoundError(f"{opts.clip}: its directory does not exist")
    if cmd == "turn":
        _check_out(opts.out, force)
    if cmd == "evolve":
        out = Path(opts.out)
        if (out / "supervisor.json").exists() and not force:
            raise FileExistsError(f"{out}/supervisor.json: exists (use --force to overwrite)")
        if not out.parent.is_dir():
            raise FileNotFoundError(f"--out: {out.parent}: the directory does not exist")
    if cmd == "course" and opts.turning:
        from mjx_gait.loop import course
        course.load_gaits(opts.turning, opts.robot)  # a bad file: one line, before physics


def main(argv=None) -> int:
    """The command line; returns the exit status (2 for a user error)."""
    p = parser(prog="python -m mjx_gait.steer")
    argv = list(sys.argv[1:] if argv is None else argv)
    args = p.parse_args(argv)
    record = loop_options.DEMOS[args.cmd][1]
    try:
        opts = options(args, record)
        lacking = records.missing(record, {f.name for f in dataclasses.fields(record)
                                           if getattr(opts, f.name) is not None})
        if lacking:
            raise ValueError(f"steer {args.cmd}: {', '.join(lacking)} required (on the command "
                             "line, or in --config's file)")
        _check_files(args.cmd, opts, args)
        module, func = STUDIES[args.cmd].split(":")
        res = getattr(importlib.import_module(f"mjx_gait.loop.{module}"), func)(opts)
    except (ValueError, FileExistsError, FileNotFoundError, checks.MissingDependency) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        from mjx_gait.app import safeio
        safeio.atomic_write(args.json, json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
