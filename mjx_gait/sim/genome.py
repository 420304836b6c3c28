"""The gait genome: box bounds, clipping, repair and feasibility (paper eqs. 3-5).

Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a Quadruped Robot
Locomotion using a Genetic Algorithm". A genome is the 7-vector

    x = (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw)

hip amplitude fore/hind (degrees), knee stance value fore/hind (degrees), hip offset
fore/hind (degrees) and the shared swing frequency (rad/s). Offsets and knee values are in
Sony's joint signs (docs/design.md#sign-convention). Every array function here takes ``(..., 7)`` arrays, is pure
``jax.numpy`` and works under ``jax.jit`` and ``jax.vmap``.

Eq. 3 boxes the amplitudes, offsets and frequency. Eq. 4 couples the genes (A >= 0, so each
``max{}`` of the paper is its ``+A/2`` branch)::

    -40 + A_FL/2 <= O_FL <= 20 - A_FL/2
    -20 + A_HL/2 <= O_HL <= 40 - A_HL/2
    -O_FL + A_FL/2 + 20 <= K_FL <= -O_FL + A_FL/2 + 50
    -O_HL + A_HL/2 - 5  <= K_HL <= -O_HL + A_HL/2 + 40

The paper gives no box for K; ours is the hull of every value eq. 4 allows once A and O are
feasible. Fore: K_FL >= -O_FL + A_FL/2 + 20 >= -(20 - A_FL/2) + A_FL/2 + 20 = A_FL >= 0.01 and
K_FL <= -O_FL + A_FL/2 + 50 <= -(-40 + A_FL/2) + A_FL/2 + 50 = 90, so K_FL in [0, 90] (the
lower edge 0 is within 0.01 of the tightest, A_FL = 0.01). Hind: K_HL >= -(40 - A_HL/2) + A_HL/2
- 5 = A_HL - 45 >= -44.99 and K_HL <= -(-20 + A_HL/2) + A_HL/2 + 40 = 60, so K_HL in [-45, 60].
Both upper edges are reached (at every A, with O at its lower limit), so the boxes are tight
there. Clipping to the K box first (eq. 5) therefore never moves a point that the repair would
keep.

Constraint handling (eq. 5 then repair): clip every gene to its box, then clip O into its
A-dependent interval, then K into its (A, O)-dependent interval. The result is feasible.

These are the ERS-7's constants (its spec, mjx_gait/robots/ers7/robot.yaml, holds the same).
Another robot has its own (:class:`mjx_gait.sim.robot.GenomeSpec`, rule "joint_limits":
``lo_hip + A/2 <= O <= hi_hip - A/2`` and ``lo_knee <= K <= hi_knee - A/2`` from its joint
ranges; with a ``shank`` window also ``s_lo <= a (O +- A/2) + b K <= s_hi`` in stance, the
shank's pitch in the model, a and b the model signs of the pair's hip and knee, and the O
interval narrowed so that K's is never empty); :func:`space` binds every function here to a
robot's bounds and rule.
"""

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

# the constants and the checks of one genome, numpy only (the command line checks a --genome
# before JAX is imported): mjx_gait.sim.genes
from mjx_gait.sim.genes import (  # noqa: F401
    A_FL, A_HL, GENES, K_FL, K_HL, KNEE_BOUNDS, LOWER, NUM_GENES, O_FL, O_HL, OFFSET_BOUNDS,
    RULES, UNITS, UPPER, W_SW, check_feasible, parse_genome)


def clip(x, lower=LOWER, upper=UPPER):
    """Clips each gene to its box (paper eq. 5).

    Args:
      x: genomes, shape (..., 7), in genome units.
      lower: lower bounds, shape (7,); defaults to LOWER.
      upper: upper bounds, shape (7,); defaults to UPPER.

    Returns:
      Array of the shape of ``x``, each gene in ``[lower, upper]``.
    """
    return jnp.clip(jnp.asarray(x), jnp.asarray(lower), jnp.asarray(upper))


def offset_limits(x, offset_bounds=OFFSET_BOUNDS, knee_bounds=KNEE_BOUNDS, shank=None):
    """Eq. 4 interval of the hip offsets given the amplitudes (with a `shank` window, narrowed
    so that the knee's interval is not empty: :func:`knee_limits`).

    Args:
      x: genomes, shape (..., 7).
      offset_bounds: ((lo, hi) fore, (lo, hi) hind), degrees (default the ERS-7's).
      knee_bounds, shank: the "joint_limits" rule's knee range and shank window.

    Returns:
      ``(lo, hi)``, each shape (..., 2) in degrees, columns (O_FL, O_HL).
    """
    x = jnp.asarray(x)
    half_a = 0.5 * x[..., A_FL:A_HL + 1]
    lo = jnp.array([b[0] for b in offset_bounds], x.dtype) + half_a
    hi = jnp.array([b[1] for b in offset_bounds], x.dtype) - half_a
    if shank is not None:
        (s_lo, s_hi), ab = shank
        a = np.array([p[0] for p in ab])
        b = np.array([p[1] for p in ab])
        k_lo = jnp.array([k[0] for k in knee_bounds], x.dtype)
        k_hi = jnp.array([k[1] for k in knee_bounds], x.dtype)
        # a O in [low, up]: K's two intervals (joint range, shank window) overlap
        low = jnp.where(b < 0, k_lo + s_lo + half_a, s_lo + 2 * half_a - k_hi)
        up = jnp.where(b < 0, k_hi + s_hi - 2 * half_a, s_hi - half_a - k_lo)
        lo = jnp.maximum(lo, jnp.where(a > 0, low, -up))
        hi = jnp.minimum(hi, jnp.where(a > 0, up, -low))
    return lo, hi


def knee_limits(x, knee_bounds=KNEE_BOUNDS, rule="eq4", shank=None):
    """Interval of the knee stance values given the amplitudes and offsets: eq. 4
    (``rule="eq4"``) or the knee joint's range less the swing lift A/2 (``"joint_limits"``).

    Args:
      x: genomes, shape (..., 7).
      knee_bounds: ((lo, hi) fore, (lo, hi) hind), degrees (default the ERS-7's).
      rule: "eq4" or "joint_limits".
      shank: "joint_limits" only: None or ((s_lo, s_hi), ((a, b) fore, (a, b) hind)): the
        stance shank pitch a (O +- A/2) + b K (degrees, the model's) kept in [s_lo, s_hi].

    Returns:
      ``(lo, hi)``, each shape (..., 2) in degrees, columns (K_FL, K_HL).
    """
    x = jnp.asarray(x)
    if rule == "joint_limits":
        half_a = 0.5 * x[..., A_FL:A_HL + 1]
        lo = jnp.broadcast_to(jnp.array([b[0] for b in knee_bounds], x.dtype), half_a.shape)
        hi = jnp.array([b[1] for b in knee_bounds], x.dtype) - half_a
        if shank is not None:
            (s_lo, s_hi), ab = shank
            a = jnp.array([p[0] for p in ab], x.dtype)
            b = jnp.array([p[1] for p in ab], x.dtype)
            o = x[..., O_FL:O_HL + 1]
            c1, c2 = b * (s_lo - a * o), b * (s_hi - a * o)
            lo = jnp.maximum(lo, jnp.minimum(c1, c2) + half_a)
            hi = jnp.minimum(hi, jnp.maximum(c1, c2) - half_a)
        return lo, hi
    base = 0.5 * x[..., A_FL:A_HL + 1] - x[..., O_FL:O_HL + 1]
    lo = base + jnp.array([b[0] for b in knee_bounds], x.dtype)
    hi = base + jnp.array([b[1] for b in knee_bounds], x.dtype)
    return lo, hi


def repair(x, offset_bounds=OFFSET_BOUNDS, knee_bounds=KNEE_BOUNDS, rule="eq4", shank=None):
    """Moves a box-feasible genome into the eq. 4 set: O first, then K.

    O is clipped into its A-dependent interval, then K into its interval computed from A and
    the repaired O. Genes already feasible are unchanged, so repair is idempotent. Expects a
    point inside the box (apply :func:`clip` first); outside it the O interval may be empty.

    Args:
      x: genomes, shape (..., 7), in genome units.

    Returns:
      Repaired genomes, shape of ``x``.
    """
    x = jnp.asarray(x)
    o_lo, o_hi = (offset_limits(x, offset_bounds) if shank is None else
                  offset_limits(x, offset_bounds, knee_bounds, shank))
    x = x.at[..., O_FL:O_HL + 1].set(jnp.clip(x[..., O_FL:O_HL + 1], o_lo, o_hi))
    k_lo, k_hi = (knee_limits(x, knee_bounds, rule) if shank is None else
                  knee_limits(x, knee_bounds, rule, shank))
    return x.at[..., K_FL:K_HL + 1].set(jnp.clip(x[..., K_FL:K_HL + 1], k_lo, k_hi))


def is_feasible(x, atol=1e-4, lower=LOWER, upper=UPPER, offset_bounds=OFFSET_BOUNDS,
                knee_bounds=KNEE_BOUNDS, rule="eq4", shank=None):
    """Whether genomes satisfy the boxes (eq. 3 and the K boxes) and eq. 4.

    Args:
      x: genomes, shape (..., 7).
      atol: slack allowed on every inequality, in the gene's units.

    Returns:
      Bool array, shape (...).
    """
    x = jnp.asarray(x)
    ok = jnp.all((x >= lower - atol) & (x <= upper + atol), axis=-1)
    o_lo, o_hi = offset_limits(x, offset_bounds, knee_bounds, shank)
    o = x[..., O_FL:O_HL + 1]
    ok &= jnp.all((o >= o_lo - atol) & (o <= o_hi + atol), axis=-1)
    k_lo, k_hi = knee_limits(x, knee_bounds, rule, shank)
    k = x[..., K_FL:K_HL + 1]
    return ok & jnp.all((k >= k_lo - atol) & (k <= k_hi + atol), axis=-1)


def random_feasible(key, n, lower=LOWER, upper=UPPER, repair_fn=repair):
    """Draws genomes uniformly in the box, then repairs them.

    Args:
      key: a ``jax.random`` key.
      n: number of genomes (static Python int).
      lower, upper, repair_fn: another robot's box and repair (:func:`space`).

    Returns:
      Feasible genomes, shape (n, 7), float32.
    """
    x = jax.random.uniform(key, (n, NUM_GENES), jnp.float32, lower, upper)
    return repair_fn(x)


@dataclasses.dataclass(frozen=True, eq=False)
class Space:
    """Every genome function bound to one robot's bounds and rule (:func:`space`): ``lower``,
    ``upper`` (7,) float32 and ``repair``, ``is_feasible``, ``random_feasible``,
    ``check_feasible``, ``parse`` as the module's functions. The ERS-7's is the module's own
    (its functions, its arrays)."""

    lower: np.ndarray
    upper: np.ndarray
    offset_bounds: tuple
    knee_bounds: tuple
    rule: str
    shank: tuple | None = None

    def repair(self, x):
        if self.rule == "eq4" and self.offset_bounds == OFFSET_BOUNDS and (
                self.knee_bounds == KNEE_BOUNDS):
            return repair(x)
        return repair(x, self.offset_bounds, self.knee_bounds, self.rule, self.shank)

    def clip(self, x):
        return clip(x, self.lower, self.upper)

    def is_feasible(self, x, atol=1e-4):
        return is_feasible(x, atol, self.lower, self.upper, self.offset_bounds,
                           self.knee_bounds, self.rule, self.shank)

    def random_feasible(self, key, n):
        return random_feasible(key, n, self.lower, self.upper, self.repair)

    def check_feasible(self, x, atol=1e-4):
        check_feasible(x, atol, self.lower, self.upper, self.offset_bounds, self.knee_bounds,
                       self.rule, self.shank, (offset_limits, knee_limits))

    def parse(self, text):
        return parse_genome(text, self)


@functools.lru_cache(maxsize=32)
def _space(lower: tuple, upper: tuple, offset_bounds: tuple, knee_bounds: tuple,
           rule: str, shank: tuple | None = None) -> Space:
    lo, hi = np.array(lower, np.float32), np.array(upper, np.float32)
    if np.array_equal(lo, LOWER) and np.array_equal(hi, UPPER):
        lo, hi = LOWER, UPPER  # the ERS-7's: the module's own arrays
    return Space(lo, hi, tuple(map(tuple, offset_bounds)), tuple(map(tuple, knee_bounds)), rule,
                 shank)


def space(spec=None) -> Space:
    """The :class:`Space` of a :class:`mjx_gait.sim.robot.GenomeSpec` (None: the ERS-7's, this
    module's constants)."""
    if spec is None:
        return _space(tuple(LOWER.tolist()), tuple(UPPER.tolist()), OFFSET_BOUNDS, KNEE_BOUNDS,
                      "eq4")
    if spec.rule not in RULES:
        raise ValueError(f"genome rule: must be one of {RULES}, got {spec.rule!r}")
    return _space(tuple(spec.lower), tuple(spec.upper), tuple(spec.offset_bounds),
                  tuple(spec.knee_bounds), spec.rule, getattr(spec, "shank", None))
