"""Run configuration: YAML -> frozen, validated dataclasses.

Every key is known: an unknown key, a wrong type or an out-of-range value is a `ConfigError`
whose one-line message names the key (dotted path) and what is wrong. `--set key=value`
overrides parse `value` as YAML and go through the same checks.

Sections and the types they are (the defaults live in those types, nowhere else; print them
all with ``python -c "from mjx_gait import config; print(config.dump(config.Config()))"``):

    name, algorithm, seed, seeds      # algorithm: a name of mjx_gait.opt.optimizer.REGISTRY
    ga:        mjx_gait.opt.ga.GAOptions (sizes of every algorithm, the GA's operators)
    eval:      EvalConfig: seconds, and the randomised worlds (mjx_gait.sim.worlds.WorldSpec)
    physics:   PhysicsConfig: backend, timestep, unroll, and mjx_gait.sim.model.PhysicsOptions
    measure:   mjx_gait.sim.objectives.MeasureOptions
    cpg:       CpgConfig: the knee rule of mjx_gait.sim.cpg
    scalarize: ScalarizeConfig: weights, reference, the normalised Tchebycheff's ideal / nadir
    moead:     mjx_gait.opt.moead.MOEADOptions
    cmaes:     mjx_gait.opt.cmaes.CMAESOptions
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mjx_gait import experiments
from mjx_gait.opt import cmaes as cmaes_lib
from mjx_gait.opt import ga as ga_lib
from mjx_gait.opt import moead as moead_lib
from mjx_gait.opt import normalize, optimizer, scalarize
from mjx_gait.sim import cpg, model, objectives, worlds
from mjx_gait.sim import gaits as gaits_lib


class ConfigError(ValueError):
    """A bad configuration; str(e) is one line naming the key."""


#: The sensor sample period (s), `model.SAMPLE_S`: a gait is at least one sample long and a
#: physics step at most one.
SAMPLE_S = model.SAMPLE_S


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key, mark):
        super().__init__(f"duplicate key {key!r}")
        self.key, self.mark = key, mark


class _UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses a mapping with a key twice (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, (str, int, float, bool)) or key is None:
                if key in seen:
                    raise _DuplicateKey(key, key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)


def _yaml_load(text: str):
    return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no arbitrary objects


#: `physics.chunk: auto` on a CPU: gaits per chunk (MJX on this 2-core CPU: 120 gaits of 1 s
#: in chunks of 30 or 60 took 9.1 / 8.8 s against 12.9 s as one batch; docs/design.md).
CHUNK_CPU = 64

_SPEC = worlds.WorldSpec()  # the defaults of eval.* (one nominal world)
_ROBOT = model.PhysicsOptions()  # the defaults of physics.paw / servo / contact


@dataclasses.dataclass(frozen=True)
class RandomizeConfig:
    """Uniform ranges of the randomised worlds (`mjx_gait.sim.worlds`); None: nominal."""

    friction: tuple | None = None  # paw-floor sliding friction coefficient (dimensionless)
    mass_scale: tuple | None = None  # x the trunk's mass and inertia
    servo_scale: tuple | None = None  # x the servos' kp and torque limit
    roughness_mm: float = _SPEC.roughness_mm  # rough floor: node heights uniform in [-h, 0] mm


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    seconds: float = 12.0
    worlds: int = _SPEC.count  # K randomised worlds per genome, in the same physics batch
    randomize: RandomizeConfig = RandomizeConfig()
    aggregate: str = _SPEC.aggregate  # over the K worlds: mean | worst | quantile (bad side)
    quantile: float = _SPEC.quantile  # q for aggregate: quantile
    fall_rule: str = _SPEC.fall_rule  # any | aggregate (worlds.WorldSpec)
    resample: str = _SPEC.resample  # new worlds every generation | fixed for the whole run


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    backend: str = "auto"
    timestep_ms: float | None = None
    unroll: int = 1  # MJX: steps unrolled per scan iteration (a GPU latency knob)
    # MJX/Warp: the physics in chunks of this many gaits, one one-device program each, so that
    # results do not depend on the device count (docs/design.md#reproducibility); null: the
    # batch split evenly over the devices in one program; auto: CHUNK_CPU on a CPU (where it
    # costs nothing, measured), null on a GPU (where it costs latency, not yet measured)
    chunk: int | str | None = "auto"
    # The simulated robot (docs/fidelity.md): paw collision "sphere" | "webots", servo law
    # "position" | "webots", contact "mujoco" | "webots".
    paw: str = _ROBOT.paw
    servo: str = _ROBOT.servo
    contact: str = _ROBOT.contact


@dataclasses.dataclass(frozen=True)
class CpgConfig:
    # knee flexion in swing: "amplitude" (A / 2, the group's raw oscillator) | "fixed"
    knee_lift: str = cpg.KNEE_LIFT
    knee_swing_deg: float = cpg.KNEE_SWING_DEG  # flexion at mid-swing when knee_lift is "fixed"
    # gait family (mjx_gait.sim.gaits, docs/gaits.md), or a list: every gait's GA in one batch
    gait: Any = gaits_lib.DEFAULT

    def gaits(self) -> tuple:
        """The gait names, a tuple (one for a single-gait run)."""
        return (self.gait,) if isinstance(self.gait, str) else tuple(self.gait)


@dataclasses.dataclass(frozen=True)
class ScalarizeConfig:
    weights: Any = "paper"  # "paper" or a tuple of (w_a, w_v, w_wsm) tuples
    reference: tuple = tuple(float(v) for v in scalarize.PAPER_REFERENCE)
    # normalized: max_i w_i (m_i - ideal_i) / (nadir_i - ideal_i) on the minimised vector
    # m = (f_a, -f_v, -f_wsm), with ideal and nadir fixed here (not estimated).
    normalized: bool = False
    ideal: tuple = tuple(float(v) for v in normalize.DEFAULT_IDEAL)  # the paper's F
    nadir: tuple = tuple(float(v) for v in normalize.DEFAULT_NADIR)  # g, -mm/s, -mm


ALGORITHMS = tuple(optimizer.REGISTRY)
"""The `algorithm` choices (:data:`mjx_gait.opt.optimizer.REGISTRY`)."""


@dataclasses.dataclass(frozen=True)
class Config:
    name: str = "run"
    # a name of optimizer.REGISTRY; every one spends seeds x W x ga.population gaits a generation
    algorithm: str = "tchebycheff_ga"
    seed: int = 0
    seeds: int = 1
    ga: ga_lib.GAOptions = ga_lib.GAOptions()
    eval: EvalConfig = EvalConfig()
    physics: PhysicsConfig = PhysicsConfig()
    measure: objectives.MeasureOptions = objectives.MeasureOptions()
    cpg: CpgConfig = CpgConfig()
    scalarize: ScalarizeConfig = ScalarizeConfig()
    moead: moead_lib.MOEADOptions = moead_lib.MOEADOptions()
    cmaes: cmaes_lib.CMAESOptions = cmaes_lib.CMAESOptions()

    # Derived views -------------------------------------------------------------------------
    def weight_matrix(self) -> np.ndarray:
        """(W, 3) weights (w_a, w_v, w_wsm)."""
        if self.scalarize.weights == "paper":
            return np.asarray(scalarize.PAPER_WEIGHTS, np.float32)
        return np.asarray(self.scalarize.weights, np.float32)

    def weight_names(self) -> list[str]:
        if self.scalarize.weights == "paper":
            return list(scalarize.PAPER_NAMES)
        return [f"W{i + 1}" for i in range(len(self.scalarize.weights))]

    def physics_chunk(self, platform: str, processes: int = 1) -> int | None:
        """The chunk size `physics.chunk` means on this platform ("cpu", "gpu", ...) and
        process count: None (one program for the batch) or gaits per chunk (one host only)."""
        chunk = self.physics.chunk
        if chunk == "auto":
            return CHUNK_CPU if platform == "cpu" and processes == 1 else None
        if chunk is not None and processes > 1:
            raise ConfigError(f"physics.chunk: {chunk} needs one host, this run has "
                              f"{processes} processes (set physics.chunk: null)")
        return chunk

    def physics_options(self):
        """The `model.PhysicsOptions` of this config (timestep, robot variants)."""
        dt = self.physics.timestep_ms
        return model.PhysicsOptions(timestep_s=None if dt is None else dt / 1e3,
                                    paw=self.physics.paw, servo=self.physics.servo,
                                    contact=self.physics.contact)

    def world_spec(self):
        """The `worlds.WorldSpec` of this config (K, ranges, aggregate rule)."""
        e, r = self.eval, self.eval.randomize
        return worlds.WorldSpec(count=e.worlds, friction=r.friction, mass_scale=r.mass_scale,
                                servo_scale=r.servo_scale, roughness_mm=r.roughness_mm,
                                aggregate=e.aggregate, quantile=e.quantile,
                                fall_rule=e.fall_rule, resample=e.resample)

    def eval_options(self):
        """The `evaluate.EvalOptions` of this config (knee rule, objective definitions)."""
        from mjx_gait import evaluate  # evaluate imports the physics backends
        return evaluate.EvalOptions(measure=self.measure, knee_lift=self.cpg.knee_lift,
                                    knee_swing_deg=self.cpg.knee_swing_deg,
                                    gaits=self.cpg.gaits())

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        w = d["scalarize"]["weights"]
        if w != "paper":
            d["scalarize"]["weights"] = [list(r) for r in w]
        for k in ("reference", "ideal", "nadir"):
            d["scalarize"][k] = list(d["scalarize"][k])
        if not isinstance(self.cpg.gait, str):
            d["cpg"]["gait"] = list(self.cpg.gait)
        rnd = d["eval"]["randomize"]
        for k in worlds.RANGES:
            if rnd[k] is not None:
                rnd[k] = list(rnd[k])
        return d


_SECTIONS = {"ga": ga_lib.GAOptions, "eval": EvalConfig, "physics": PhysicsConfig,
             "measure": objectives.MeasureOptions, "cpg": CpgConfig,
             "scalarize": ScalarizeConfig, "moead": moead_lib.MOEADOptions,
             "cmaes": cmaes_lib.CMAESOptions}
"""The sections; those of the library (ga, measure, moead, cmaes) validate themselves."""
#: Keys that take one of a few words.
_CHOICES = {
    "physics.backend": ("auto", "mjx", "warp", "mujoco"),
    "physics.paw": model.PAWS,
    "physics.servo": model.SERVOS,
    "physics.contact": model.CONTACTS,
    "cpg.knee_lift": cpg.KNEE_LIFTS,
    "eval.aggregate": worlds.AGGREGATES,
    "eval.fall_rule": worlds.FALL_RULES,
    "eval.resample": worlds.RESAMPLES,
}
#: Upper bounds of the randomised ranges (a typo guard, not physics).
_RANGE_MAX = {"friction": 3.0, "mass_scale": 3.0, "servo_scale": 3.0}
_ROUGHNESS_MAX_MM = 30.0


def _randomize(key: str, value) -> RandomizeConfig:
    """`eval.randomize`: a mapping of [lo, hi] ranges and roughness_mm."""
    if value is None:
        return RandomizeConfig()
    if not isinstance(value, dict):
        raise ConfigError(f"{key}: must be a mapping (friction, mass_scale, servo_scale, "
                          f"roughness_mm), got {value!r}")
    known = [f.name for f in dataclasses.fields(RandomizeConfig)]
    kw = {}
    for k, v in value.items():
        sub = f"{key}.{k}"
        if k not in known:
            raise ConfigError(f"{sub}: unknown key (known: {', '.join(known)})")
        if k == "roughness_mm":
            h = _scalar(sub, v, float)
            if not 0.0 <= h <= _ROUGHNESS_MAX_MM:
                raise ConfigError(f"{sub}: must be in 0..{_ROUGHNESS_MAX_MM:g} mm, got {v!r}")
            kw[k] = h
        elif v is not None:
            if not isinstance(v, (list, tuple)) or len(v) != 2:
                raise ConfigError(f"{sub}: must be a range [lo, hi], got {v!r}")
            lo, hi = (_scalar(f"{sub}[{i}]", x, float) for i, x in enumerate(v))
            if not 0.0 < lo <= hi <= _RANGE_MAX[k]:
                raise ConfigError(
                    f"{sub}: must be [lo, hi] with 0 < lo <= hi <= {_RANGE_MAX[k]:g}, got {v!r}")
            kw[k] = (lo, hi)
    return RandomizeConfig(**kw)


def _numeric_text(value):
    """A number written as text (YAML 1.1 reads `1e9` or `1.5e-3` as a string), else `value`."""
    if isinstance(value, str):
        try:
            return int(value) if re.fullmatch(r"[+-]?\d+", value.strip()) else float(value)
        except ValueError:
            pass
    return value


def _scalar(key: str, value, kind):
    if kind in (int, float):
        value = _numeric_text(value)
    if kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: must be an integer, got {value!r}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{key}: must be finite, got {value!r}")
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: must be a string, got {value!r}")
        return value
    raise AssertionError(kind)


def _vector3(key: str, value) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(f"{key}: must be a list of 3 numbers [w_a, w_v, w_wsm], got {value!r}")
    return tuple(_scalar(f"{key}[{i}]", v, float) for i, v in enumerate(value))


def from_dict(raw: Any) -> Config:
    """Validates a parsed YAML mapping into a Config (defaults for missing keys)."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"top level: must be a mapping of keys, got {type(raw).__name__}")
    top = {f.name: f for f in dataclasses.fields(Config)}
    for k in raw:
        if k not in top:
            raise ConfigError(f"{k}: unknown key (known: {', '.join(top)})")
    vals = {}
    for k in ("name", "seed", "seeds", "algorithm"):
        if k in raw:
            vals[k] = _scalar(k, raw[k], {"name": str, "seed": int, "seeds": int,
                                          "algorithm": str}[k])
    for sec, cls in _SECTIONS.items():
        sub = raw.get(sec, {}) or {}
        if not isinstance(sub, dict):
            raise ConfigError(f"{sec}: must be a mapping, got {sub!r}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        kw = {}
        for k, v in sub.items():
            key = f"{sec}.{k}"
            if k not in fields:
                raise ConfigError(f"{key}: unknown key (known: {', '.join(fields)})")
            if sec == "scalarize" and k == "weights":
                if v == "paper":
                    kw[k] = "paper"
                elif isinstance(v, (list, tuple)) and v:
                    kw[k] = tuple(_vector3(f"{key}[{i}]", r) for i, r in enumerate(v))
                else:
                    raise ConfigError(
                        f"{key}: must be 'paper' or a non-empty list of [w_a, w_v, w_wsm]")
            elif sec == "scalarize" and k in ("reference", "ideal", "nadir"):
                kw[k] = _vector3(key, v)
            elif sec == "scalarize" and k == "normalized":
                if not isinstance(v, bool):
                    raise ConfigError(f"{key}: must be true or false, got {v!r}")
                kw[k] = v
            elif sec == "eval" and k == "randomize":
                kw[k] = _randomize(key, v)
            elif sec == "physics" and k == "timestep_ms":
                kw[k] = None if v is None else _scalar(key, v, float)
            elif sec == "cpg" and k == "gait":
                try:
                    names = gaits_lib.check(v)
                except ValueError as e:
                    raise ConfigError(f"cpg.{e}") from None
                kw[k] = v if isinstance(v, str) else names
            elif sec == "physics" and k == "chunk":
                kw[k] = v if v is None or v == "auto" else _scalar(key, v, int)
            else:
                kind = type(fields[k].default)
                kw[k] = _scalar(key, v, kind)
        try:
            vals[sec] = cls(**kw)
        except ValueError as e:  # the library's own check, "key: what, got value"
            raise ConfigError(f"{sec}.{e}") from None
    cfg = Config(**vals)
    _check_ranges(cfg)
    return cfg


def _check_ranges(c: Config) -> None:
    def need(ok, key, what, value):
        if not ok:
            raise ConfigError(f"{key}: {what}, got {value!r}")

    need(re.fullmatch(r"[A-Za-z0-9._-]+", c.name) is not None, "name",
         "must be letters, digits, '.', '_' or '-'", c.name)
    need(c.seed >= 0, "seed", "must be >= 0", c.seed)
    need(c.seeds >= 1, "seeds", "must be >= 1", c.seeds)
    need(c.algorithm in ALGORITHMS, "algorithm", f"must be one of {', '.join(ALGORITHMS)}",
         c.algorithm)
    need(c.eval.seconds > 0, "eval.seconds", "must be > 0 (seconds)", c.eval.seconds)
    need(c.eval.seconds >= SAMPLE_S, "eval.seconds",
         f"must be at least one {SAMPLE_S * 1e3:g} ms sensor sample", c.eval.seconds)
    need(c.eval.seconds <= 600, "eval.seconds", "must be <= 600 s", c.eval.seconds)
    e = c.eval
    need(1 <= e.worlds <= 1024, "eval.worlds", "must be in 1..1024", e.worlds)
    need(0.0 <= e.quantile <= 1.0, "eval.quantile", "must be in [0, 1]", e.quantile)
    spec_randomized = any(getattr(e.randomize, k) is not None for k in worlds.RANGES) or (
        e.randomize.roughness_mm > 0)
    need(e.worlds == 1 or spec_randomized, "eval.worlds",
         "worlds > 1 need eval.randomize (with nothing randomised the worlds are identical)",
         e.worlds)
    for key, allowed in _CHOICES.items():
        sec, k = key.split(".")
        v = getattr(getattr(c, sec), k)
        need(v in allowed, key, f"must be one of {', '.join(allowed)}", v)
    need(0.0 <= c.cpg.knee_swing_deg <= 90.0, "cpg.knee_swing_deg", "must be in 0..90 degrees",
         c.cpg.knee_swing_deg)
    need(1 <= c.physics.unroll <= 64, "physics.unroll", "must be in 1..64", c.physics.unroll)
    if c.physics.chunk not in (None, "auto"):
        need(c.physics.chunk >= 1, "physics.chunk", "must be >= 1, auto or null",
             c.physics.chunk)
    dt = c.physics.timestep_ms
    if dt is not None:
        need(dt > 0 and abs(dt - round(dt)) < 1e-9, "physics.timestep_ms",
             "must be a positive whole number of milliseconds", dt)
        need(dt <= SAMPLE_S * 1e3, "physics.timestep_ms",
             f"must be at most one {SAMPLE_S * 1e3:g} ms sensor sample", dt)
    ideal, nadir = c.scalarize.ideal, c.scalarize.nadir
    need(all(n > i for i, n in zip(ideal, nadir)), "scalarize.nadir",
         f"must exceed scalarize.ideal {list(ideal)} in every objective (inverted bounds)",
         list(nadir))
    w = c.scalarize.weights
    if w != "paper":
        for i, row in enumerate(w):
            need(min(row) >= 0, f"scalarize.weights[{i}]", "weights must be >= 0", list(row))
            need(abs(sum(row) - 1.0) <= 1e-3, f"scalarize.weights[{i}]",
                 "weights must sum to 1", list(row))


def load(path: str | Path, overrides: list[str] = ()) -> Config:
    """Reads and validates a YAML config, applying `key=value` overrides (value parsed as YAML).

    `path` is a file or the name of a shipped experiment (``quick``, ``paper``: see
    :mod:`mjx_gait.experiments`).

    Raises:
      ConfigError: one line naming the file or key.
    """
    path = experiments.find(path)
    if not path.is_file():
        raise ConfigError(f"{path}: config file not found (shipped experiments: "
                          f"{', '.join(experiments.names())})")
    try:
        raw = _yaml_load(path.read_text())
    except _DuplicateKey as e:
        raise ConfigError(f"{path}: duplicate key {e.key!r} (line {e.mark.line + 1})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: malformed YAML{where}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read: {e}") from None
    if raw is None:
        raise ConfigError(f"{path}: empty config (no keys; experiments/quick.yaml is a start)")
    return apply_overrides(raw, overrides)


def apply_overrides(raw: Any, overrides: list[str] = ()) -> Config:
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ConfigError(f"top level: must be a mapping of keys, got {type(raw).__name__}")
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"--set {item}: expected key=value")
        key, text = item.split("=", 1)
        try:
            value = _yaml_load(text)
        except yaml.YAMLError:
            raise ConfigError(f"--set {key}: value {text!r} is not valid YAML") from None
        _set_dotted(raw, key.strip(), value)
    return from_dict(raw)


def _set_dotted(raw: dict, key: str, value) -> None:
    """Sets ``raw[a][b][c] = value`` for ``key = "a.b.c"`` (any depth), creating missing
    mappings (copies: the caller's nested dicts are not changed). Unknown keys are left to
    :func:`from_dict`, which names them."""
    parts = key.split(".")
    if not all(parts):
        raise ConfigError(f"--set {key}: empty key part")
    node = raw
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = {}
        elif not isinstance(child, dict):
            raise ConfigError(f"{'.'.join(parts[:i + 1])}: must be a mapping, got {child!r}")
        node[part] = child = dict(child)
        node = child
    node[parts[-1]] = value


def dump(cfg: Config) -> str:
    return yaml.safe_dump(cfg.to_dict(), sort_keys=False)
