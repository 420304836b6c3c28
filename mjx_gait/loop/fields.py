"""The closed-loop studies' option fields, no JAX, MuJoCo or NumPy at import: each parser
takes a value as a command line gives it (text) or as YAML does (a number, a list) and returns
the record's value (tuples for lists), or raises ValueError saying what is wrong
(`sim/records.py` names the key); and the fields several records share (a genome, the
duration, the steering gain, a PNG).
"""

from __future__ import annotations

import math

from mjx_gait.sim import gaits as gaits_lib
from mjx_gait.sim.records import option

#: The slow crawl that steers monotonically (docs/closed-loop.md), and the fast amble of
#: docs/fidelity.md.
STEER_GENOME = "30,30,40,10,-5,10,8"
AMBLE_GENOME = "45,40,50,5,-5,15,11"
_GENES = "A_FL,A_HL,K_FL,K_HL,O_FL,O_HL,w_sw (degrees x6, rad/s)"


def number(ok=lambda v: True, what: str = ""):
    """A finite number for which ok(v) holds ("must be {what}" otherwise)."""
    def parse(v):
        try:
            x = float(v) if not isinstance(v, bool) else math.nan
        except (TypeError, ValueError):
            raise ValueError(f"not a number: {v!r}") from None
        if not (math.isfinite(x) and ok(x)):
            raise ValueError(f"must be {what}, got {v!r}" if what else f"must be finite: {v!r}")
        return x
    return parse


positive = number(lambda v: v > 0, "a positive number")
nonnegative = number(lambda v: v >= 0, "a number >= 0")


def int_in(lo: int, hi: int):
    """An integer in lo..hi."""
    def parse(v):
        try:
            x = int(v) if not isinstance(v, (bool, float)) else None
        except (TypeError, ValueError):
            x = None
        if x is None:
            raise ValueError(f"not an integer: {v!r}")
        if not lo <= x <= hi:
            raise ValueError(f"must be {lo}..{hi}, got {x}")
        return x
    return parse


count = int_in(1, 4096)
integer = int_in(-2**31, 2**31 - 1)


def _items(v, sep=","):
    """A list's items: text split at `sep`, a YAML list as it is, a scalar as one item."""
    if isinstance(v, str):
        return [t.strip() for t in v.split(sep)]
    return list(v) if isinstance(v, (list, tuple)) else [v]


def numbers(ok=lambda v: True, what: str = "each must be finite"):
    """A list of finite numbers (text comma-separated), each for which ok(v) holds."""
    def parse(v):
        try:
            vals = tuple(float(x) for x in _items(v) if not isinstance(x, bool))
        except (TypeError, ValueError):
            raise ValueError(f"not a comma-separated list of numbers: {v!r}") from None
        if not vals or len(vals) != len(_items(v)) or not all(map(math.isfinite, vals)):
            raise ValueError(f"numbers must be finite: {v!r}")
        if not all(ok(x) for x in vals):
            raise ValueError(f"{what}, got {v!r}")
        return vals
    return parse


def genome(v) -> tuple:
    """A feasible genome (`sim/genes.parse_genome`: NumPy, imported when a genome is parsed)."""
    from mjx_gait.sim import genes
    text = v if isinstance(v, str) else ",".join(map(str, _items(v)))
    return tuple(float(x) for x in genes.parse_genome(text))


def genomes(v) -> tuple:
    """Genomes separated by ';' (or a YAML list of genomes), (G, 7)."""
    return tuple(genome(g) for g in _items(v, ";"))


def families(v) -> tuple:
    """Gait families of `sim/gaits.py`, comma-separated."""
    vals = tuple(str(x) for x in _items(v))
    bad = [x for x in vals if x not in gaits_lib.NAMES]
    if bad:
        raise ValueError(f"unknown gait famil{'y' if len(bad) == 1 else 'ies'} "
                         f"{', '.join(map(repr, bad))} (choose from {', '.join(gaits_lib.NAMES)})")
    return vals


def distinct_families(v) -> tuple:
    """Gait families, comma-separated, none twice."""
    vals = families(v)
    if len(set(vals)) != len(vals):
        raise ValueError(f"a family named twice: {v!r}")
    return vals


def text(v) -> str:
    if not isinstance(v, str):
        raise ValueError(f"must be a string, got {v!r}")
    return v


def genome_field(default: str, what: str):
    return option(tuple(float(x) for x in default.split(",")), parse=genome, metavar="G",
                  help=f"the gait, {_GENES} (default: {what}, {default})")


def seconds_field(default: float):
    return option(default, parse=positive, help=f"gait duration (s), default {default:g}")


def gain_field():
    return option(0.5, parse=number(lambda v: 0 <= v <= 1, "in [0, 1]"),
                  help="steering gain: hip-amplitude change per unit steering, in [0, 1] "
                       "(default 0.5)")


def png_field(what="a top-view plot"):
    return option(None, parse=text, metavar="FILE", help=f"also write {what} (PNG)")


def robot_name(v) -> str:
    """A robot (`--robot`): a shipped robot's name as it is, or a robot.yaml path (or a folder
    holding one) made absolute; its keys checked (`sim/robot.check_spec`: no MuJoCo, no JAX),
    its model when the study loads it. A bad one: one line (the RobotError's)."""
    from mjx_gait.sim import robot as robot_lib
    name = text(v)
    path = robot_lib.check_spec(name)
    shipped = "/" not in name and path == robot_lib.DIR / name / "robot.yaml"
    return name if shipped else str(path)


def robot_field():
    return option("ers7", parse=robot_name, metavar="NAME|robot.yaml",
                  help="the robot: a shipped robot's name (mjx_gait/robots/) or a robot.yaml "
                       "path, as a run config's robot: (default ers7); its default gaits "
                       "(robot.yaml loop_gaits:), fall rules, senses and reference speed")
