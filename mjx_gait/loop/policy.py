"""The evolvable switching supervisor: sensed signals, a weighted alarm, hysteresis and dwell.

`supervisors.SWITCHER` switches on one hand-tuned signal (the filtered tilt). `POLICY` is its
generalisation whose every constant is a gene (`GENES`), so an optimiser designs the controller
(`loop/evolve.py`, docs/closed-loop.md#the-evolved-supervisor). Per 30 ms sample it computes
the signals of `SIGNALS` from what the robot senses (`closedloop.Sensed`), each divided by its
nominal scale, and the alarm

    alarm <- alarm + a (sum_i w_i f_i - alarm),     a = 1 - exp(-dt / filter_s)

or, with the combination rule "any" (`POLICY_ANY`, `COMBINE`), each signal filtered on its own,
f_i <- f_i + a (f_i' - f_i), and alarm = max_i w_i f_i: a threshold up / w_i per signal, any one
of them trips it (w_i = 0 switches a signal off), where the summed rule mixes them into one.
It moves from the pool's `fast` gait to its `calm` gait when the alarm exceeds `up`, back when
it falls below `up (1 - hysteresis)`, at most once per `dwell_s`; the CPG's parameters then
move to the new gait with the time constant `transition_s` (`Command.tau_s`). Which two gaits
are genes too: indices into a pool of G gaits (`pool_index`).

Signals (all from the robot's own sensors, `Sensed`; scales are the nominal magnitudes that
make the weights comparable):

  tilt      max(|roll|, |pitch|) of the torso, degrees / 10
  rate      |d roll / dt| + |d pitch / dt| between samples, deg/s / 100 (the ERS-7 has no
            gyroscope: the attitude's finite difference)
  vibration | |acc| - g | of the torso accelerometer, m/s^2 / 5 (filtered: the windowed mean)
  slip      mean horizontal speed of the paws in contact between samples, mm/s / 50
  support   1 when at most one paw presses the floor, else 0 (filtered: the share of the
            window with poor support; the crawl keeps three paws down)
  probe     |chest probe reading - its first reading| (m) / 0.01: the floor ahead is not where
            it was at the start (a hole, a bump, a slope); 0 without a probe
  probe_rate  |chest probe reading - its reading a sample before| / 30 ms, m/s / 0.1: the floor
            ahead is broken (a rough floor makes the reading jump from sample to sample, a slope
            moves it slowly); 0 without a probe. Only with the 14-gene genome (`GENES_RATE`,
            `steer evolve --probe-rate`): a 13-gene genome (`GENES`, the first studies') is the
            policy of the six signals above, computed as before.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from mjx_gait.sim import objectives, physics
from mjx_gait.loop import closedloop, options

G = objectives.G  # m/s^2 per g, as the vibration objective's
SIGNALS = ("tilt", "rate", "vibration", "slip", "support", "probe", "probe_rate")
SCALES = np.array([10.0, 100.0, 5.0, 50.0, 1.0, 0.01, 0.1], np.float32)
#: The signals a 13-gene genome weighs (the first six); the 14-gene one adds the probe's rate.
BASE_SIGNALS = 6
#: The genome: name, lower, upper, unit. Weights are dimensionless, `up` in scaled units.
GENES = (
    ("w_tilt", 0.0, 1.0, ""), ("w_rate", 0.0, 1.0, ""), ("w_vibration", 0.0, 1.0, ""),
    ("w_slip", 0.0, 1.0, ""), ("w_support", 0.0, 1.0, ""), ("w_probe", 0.0, 1.0, ""),
    ("up", 0.05, 3.0, "scaled"), ("hysteresis", 0.05, 0.95, "share of up"),
    ("filter_s", 0.05, 2.0, "s"), ("dwell_s", 0.1, 3.0, "s"), ("transition_s", 0.05, 1.5, "s"),
    ("fast", 0.0, 1.0, "pool position"), ("calm", 0.0, 1.0, "pool position"),
)
#: The genome with the probe's rate (`steer evolve --probe-rate`): its weight appended last, so
#: every other gene keeps its place.
GENES_RATE = GENES + (("w_probe_rate", 0.0, 1.0, ""),)


def genome(probe_rate: bool = False):
    """(names, lower, upper) of the genome: `GENES`, or `GENES_RATE` with the probe's rate."""
    genes = GENES_RATE if probe_rate else GENES
    return (tuple(g[0] for g in genes), np.array([g[1] for g in genes], np.float32),
            np.array([g[2] for g in genes], np.float32))


NAMES, LOWER, UPPER = genome()  # the 13-gene genome's


def pool_index(u, pool_size: int):
    """The pool gait at position u in [0, 1]: floor(u G), clipped to G - 1."""
    return jnp.clip(jnp.floor(jnp.asarray(u) * pool_size).astype(jnp.int32), 0, pool_size - 1)


class PolicyState(NamedTuple):
    calm: jnp.ndarray  # () int32: 0 on the fast gait, 1 on the calm one
    alarm: jnp.ndarray  # () filtered weighted signal
    since: jnp.ndarray  # () s since the last switch
    last: jnp.ndarray  # (2,) roll, pitch at the last sample (deg)
    paws: jnp.ndarray  # (4, 2) paw x, y at the last sample (m)
    probe0: jnp.ndarray  # () the probe's first reading (m; -1: not yet read)
    k: jnp.ndarray  # () samples seen
    level: jnp.ndarray  # (W,) each weighed signal filtered on its own (rule "any"; else 0)
    probe_last: jnp.ndarray  # () the probe's reading at the last sample (m; -1: none)


def _init(p):
    z = jnp.zeros((), jnp.float32)
    w = p["weights"].shape[-1]  # static: the signals the genome weighs
    return PolicyState(jnp.zeros((), jnp.int32), z, z, jnp.zeros(2, jnp.float32),
                       jnp.zeros((4, 2), jnp.float32), jnp.float32(-1.0), jnp.zeros((), jnp.int32),
                       jnp.zeros(w, jnp.float32), jnp.float32(-1.0))


def signals(p, state: PolicyState, sensed: closedloop.Sensed):
    """(SIGNALS,) the scaled signals of one sample (the first sample's rates and slip are 0;
    the probe's rate is 0 while it or its last reading is missing)."""
    dt = p["sample_s"]
    first = state.k == 0
    att = jnp.stack([sensed.roll, sensed.pitch]).astype(jnp.float32)
    rate = jnp.where(first, 0.0, jnp.sum(jnp.abs(att - state.last)) / dt)
    vib = jnp.abs(jnp.linalg.norm(sensed.acc) - G)
    paws = sensed.paw_pos[:, :2].astype(jnp.float32)
    speed = jnp.linalg.norm(paws - state.paws, axis=-1) / dt * 1e3  # mm/s
    down = sensed.contact.astype(jnp.float32)
    slip = jnp.where(first, 0.0, jnp.sum(speed * down) / jnp.maximum(jnp.sum(down), 1.0))
    support = (jnp.sum(down) <= 1).astype(jnp.float32)
    probe0 = jnp.where(state.probe0 < 0, sensed.probe, state.probe0)
    probe = jnp.where((sensed.probe < 0) | (probe0 < 0), 0.0, jnp.abs(sensed.probe - probe0))
    seen = (sensed.probe >= 0) & (state.probe_last >= 0)
    probe_rate = jnp.where(seen, jnp.abs(sensed.probe - state.probe_last) / dt, 0.0)
    tilt = jnp.maximum(jnp.abs(sensed.roll), jnp.abs(sensed.pitch))
    raw = jnp.stack([tilt, rate, vib, slip, support, probe, probe_rate]).astype(jnp.float32)
    return raw / SCALES, att, paws, probe0


def _step(p, state: PolicyState, sensed, combine: str = "sum"):
    dt = p["sample_s"]
    f, att, paws, probe0 = signals(p, state, sensed)
    f = f[:p["weights"].shape[-1]]  # the signals the genome weighs (13 genes: the first six)
    a = 1.0 - jnp.exp(-dt / p["filter_s"])
    if combine == "any":  # a threshold per signal: the largest weighted filtered signal
        level = state.level + a * (f - state.level)
        alarm = jnp.max(p["weights"] * level)
    else:  # one summed alarm, filtered (the rule of the first evolved supervisors)
        level = state.level  # unused by this rule: not filtered
        alarm = state.alarm + a * (jnp.dot(p["weights"], f) - state.alarm)
    ready = state.since + dt >= p["dwell_s"]
    up = ready & (state.calm == 0) & (alarm > p["up"])
    down = ready & (state.calm == 1) & (alarm < p["up"] * (1.0 - p["hysteresis"]))
    calm = jnp.where(up, 1, jnp.where(down, 0, state.calm)).astype(jnp.int32)
    since = jnp.where(up | down, 0.0, state.since + dt)
    index = jnp.where(calm == 1, p["calm_index"], p["fast_index"])
    family = p["pool_family"][index] if "pool_family" in p else None  # static: the pool's kind
    cmd = closedloop.Command(p["pool"][index], p["steer"], family=family,
                             tau_s=p["transition_s"])
    return PolicyState(calm, alarm, since, att, paws, probe0, state.k + 1, level,
                       sensed.probe.astype(jnp.float32)), cmd


def _step_any(p, state: PolicyState, sensed):
    return _step(p, state, sensed, "any")


POLICY = closedloop.Supervisor(_init, _step)
POLICY_ANY = closedloop.Supervisor(_init, _step_any)
#: The combination rules of the signals (`steer evolve --combine`): the supervisor of each.
COMBINE = dict(zip(options.COMBINE_RULES, (POLICY, POLICY_ANY)))


def decode(genes) -> dict:
    """A genome (13,) or (14,) as named values (floats), for tables and JSON."""
    g = np.asarray(genes, np.float64)
    return {n: float(v) for n, v in zip(genome(len(g) == len(GENES_RATE))[0], g)}


def params(genes, pool, steer=0.0, sample_s=physics.Timing().sample_period_s,
           pool_family=None, start_on_fast: bool = False):
    """POLICY's params for N robots from genomes (N, 13) (`GENES`; (N, 14) `GENES_RATE`, the
    probe's rate weighed too) and a pool (G, 7) of gaits;
    pool_family: None (the loop's one family) or (G,) each pool gait's index into
    `LoopOptions.families` (the loop then switches families with the gait); start_on_fast
    (with pool_family): each robot's loop starts on its fast gait's family
    (`closedloop.start`'s start_family) instead of the loop's first family.

    Raises:
      ValueError: genomes of the wrong shape or outside the bounds, or a pool not (G >= 1, 7).
    """
    g = np.asarray(genes, np.float32)
    if g.ndim != 2 or g.shape[1] not in (len(GENES), len(GENES_RATE)):
        raise ValueError(f"supervisor genome: must be (N, {len(GENES)}) or (N, "
                         f"{len(GENES_RATE)}) with the probe's rate, got {g.shape}")
    names, lower, upper = genome(g.shape[1] == len(GENES_RATE))
    if np.any(g < lower - 1e-6) or np.any(g > upper + 1e-6):
        bad = int(np.argmax(np.any((g < lower - 1e-6) | (g > upper + 1e-6), 0)))
        raise ValueError(f"supervisor genome: {names[bad]} outside [{lower[bad]:g}, "
                         f"{upper[bad]:g}]")
    pool = np.asarray(pool, np.float32)
    if pool.ndim != 2 or pool.shape[1] != 7 or len(pool) < 1:
        raise ValueError(f"gait pool: must be (G >= 1, 7), got shape {pool.shape}")
    n, col = len(g), {name: g[:, i] for i, name in enumerate(names)}
    weights = g[:, :BASE_SIGNALS] if len(names) == len(GENES) else np.concatenate(
        [g[:, :BASE_SIGNALS], g[:, len(GENES):]], axis=1)  # in the order of SIGNALS
    extra = {}
    if pool_family is not None:
        fam = np.asarray(pool_family, np.int32)
        if fam.shape != (len(pool),):
            raise ValueError(f"pool_family: one family index per pool gait ({len(pool)}), got "
                             f"shape {fam.shape}")
        extra["pool_family"] = jnp.broadcast_to(jnp.asarray(fam), (n, len(pool)))
        if start_on_fast:
            extra["start_family"] = jnp.asarray(fam)[pool_index(col["fast"], len(pool))]
    elif start_on_fast:
        raise ValueError("start_on_fast: needs pool_family (a pool across gait families)")
    return {**extra,"weights": jnp.asarray(weights),
            "up": jnp.asarray(col["up"]), "hysteresis": jnp.asarray(col["hysteresis"]),
            "filter_s": jnp.asarray(col["filter_s"]), "dwell_s": jnp.asarray(col["dwell_s"]),
            "transition_s": jnp.asarray(col["transition_s"]),
            "fast_index": pool_index(col["fast"], len(pool)),
            "calm_index": pool_index(col["calm"], len(pool)),
            "pool": jnp.broadcast_to(jnp.asarray(pool), (n,) + pool.shape),
            "steer": jnp.zeros((n,), jnp.float32) + jnp.float32(steer),
            "sample_s": jnp.full((n,), sample_s, jnp.float32)}
