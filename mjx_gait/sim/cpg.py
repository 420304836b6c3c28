"""Hopf-oscillator Central Pattern Generator for the ERS-7 crawl gait; pure JAX, no MuJoCo.

Reference: Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a
Quadruped Robot Locomotion using a Genetic Algorithm" (University of Minho). The paper does not
print its CPG; this is the group's published Hopf-oscillator CPG (docs/design.md#the-cpg).

One normalised Hopf oscillator (mu = 1) per leg, legs ordered (LF, RF, LH, RH), integrated by
explicit Euler at ``dt_s`` (1 ms by default)::

    r^2 = x^2 + z^2
    w   = w_st s(B z) + w_sw s(-B z),   s = logistic,   w_st = w_sw (1 - BETA) / BETA
    dx  = ALPHA (1 - r^2) x - w z + k sum_j [R(theta_ij) u_j - u_i]_x
    dz  = ALPHA (1 - r^2) z + w x + k sum_j [R(theta_ij) u_j - u_i]_z
    u = (x, z),  theta_ij = 2 pi (PHASES[j] - PHASES[i]),  k = COUPLING_C w_sw

Sign of theta: the oscillator turns counter-clockwise in (x, z) (dz = +w x), so a leg that lags
by phi_i - phi_j is behind u_j in angle, and R(theta_ij) u_j = R(-2 pi (phi_i - phi_j)) u_j is
u_j turned back by that lag; the coupling pulls u_i toward it. (Angle and time phase differ on
this non-uniform-speed oscillator, but the network is symmetric under the leg cycle
LF -> RH -> RF -> LH, each step adding 0.25 to phi, so the locked solution has every leg a copy
of the one before delayed by exactly a quarter period.)

``z >= 0`` is the slow half (w -> w_st): the stance phase, BETA = 0.75 of the period; ``z < 0``
is the swing. The nominal period is pi / w_st of stance plus pi / w_sw of swing, 4 pi / w_sw.
Lift-off (stance -> swing, z crossing 0 downward at x = -1) runs LF -> RH -> RF -> LH a quarter
period apart (crawl; contralateral legs in antiphase).

Joint targets, degrees, in Sony's joint signs (those of the Webots ERS-7 the paper used; fore
J1 positive swings the leg forward, hind J1 positive swings it backward; J3 positive flexes the
knee on both pairs and lifts the paw)::

    fore hip = O_FL + (A_FL / 2) x        hind hip = O_HL - (A_HL / 2) x
    knee     = K + knee_swing_deg * max(-z, 0)     (K in stance, flexed in swing)

In stance x runs from +1 to -1, so the fore hip angle decreases and the hind hip angle increases:
every paw moves backward relative to the body, which pushes the robot forward. Left and right
legs of a pair share A, O and K.

Phase-locked start: every trajectory begins on the locked network. Each oscillator is first put
at the point of the uncoupled limit cycle (r = 1, sharp switch B -> inf: stance angles 0..pi
covered at w_st in BETA of the period, swing pi..2 pi at w_sw) that is PHASES[i] of a period
behind LF, LF at the start of its stance. That is close to, not exactly on, the locked state of
the smooth, coupled network (the coupling bends the waveform a little), so the network is then
pre-integrated for TRANSIENT_PERIODS nominal periods with explicit Euler at a step of
(4 pi / w_sw) / TRANSIENT_STEPS_PER_PERIOD: a static step count (jit-friendly although w_sw is
traced) that covers the same number of periods at every frequency, so that the first output
cycle is already the steady one (measured in docs/design.md#the-cpg).

Gait families (``gait=``, :mod:`mjx_gait.sim.gaits`): PHASES and BETA above are the crawl's;
the walk, trot, pace and bound change only the phases and the duty (the swing lasts pi / w_sw
in every gait, the period is pi / (w_sw (1 - duty))). A batch may mix gaits: rows of 8 columns,
the 7 genes and the gait's index in ``gaits`` (``batch_joint_targets``).

Genome order (7,): (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw), degrees x 6 and rad/s.
"""

import functools
import math
import numbers
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from mjx_gait.sim import gaits as gaits_lib
from mjx_gait.sim.genome import A_FL, A_HL, K_FL, K_HL, NUM_GENES, O_FL, O_HL, W_SW
from mjx_gait.sim import robot as robot_legs
from mjx_gait.sim.options import KNEE_LIFT, KNEE_LIFTS, KNEE_SWING_DEG, check_knee_lift  # noqa: F401

# Oscillator constants (docs/design.md#the-cpg).
ALPHA = 10.0
"""Convergence rate to the unit limit cycle, 1/s."""
B = 50.0
"""Steepness of the logistic stance/swing switch on z."""
BETA = gaits_lib.TABLE["crawl"].duty
"""Duty factor: the stance fraction of a period (crawl, three paws down; 0.75)."""
COUPLING_C = 0.02
"""Coupling gain per unit swing frequency: k = COUPLING_C * w_sw, in 1/s.

The diffusive coupling locks the phases and bends the waveform a little (duty, period and hip
mean slightly off their nominal values); 0.02 is the design value, chosen against 0, 0.01 and
0.05 in docs/design.md#the-cpg.
"""
PHASES = gaits_lib.TABLE["crawl"].phases
"""Lift-off phase of each leg (LF, RF, LH, RH), fraction of a period behind LF (crawl:
(0, 0.5, 0.75, 0.25))."""
TRANSIENT_PERIODS = 3
"""Nominal periods pre-integrated before the first output row (phase-locked start)."""
TRANSIENT_STEPS_PER_PERIOD = 500
"""Euler steps per nominal period in the pre-integrated transient."""

LEGS = robot_legs.LEGS
"""Leg order of the leg axis (the robot spec's, :data:`mjx_gait.sim.robot.LEGS`)."""
JOINTS = ("hip", "knee")
"""Joint order of the joint axis (J1 hip pitch, J3 knee)."""
# Genome indices (fore, hind pairs).
_A, _K, _O, _W = (slice(A_FL, A_HL + 1), slice(K_FL, K_HL + 1), slice(O_FL, O_HL + 1), W_SW)
# Pair (0 fore, 1 hind) of each leg, and the sign of the oscillator term in the hip target.
_PAIR = np.array([0, 0, 1, 1])
_HIP_SIGN = np.array([1.0, 1.0, -1.0, -1.0], dtype=np.float32)

_NUM_LEGS = len(LEGS)
DEFAULT_GAIT = gaits_lib.DEFAULT


class _Network(NamedTuple):
    """A gait's static constants: rot (4, 4, 2, 2) float32, R(theta_ij) acting on u_j; start
    (4, 2) float32, the uncoupled start; ratio w_st / w_sw; period x w_sw (s rad/s)."""

    rot: np.ndarray
    start: np.ndarray
    ratio: float
    period: float


@functools.lru_cache(maxsize=None)
def _network(gait):
    phases, beta = gaits_lib.TABLE[gait]
    phi = np.asarray(phases, dtype=np.float64)
    theta = 2.0 * np.pi * (phi[None, :] - phi[:, None])  # theta_ij, (4, 4)
    # R(theta_ij) as (i, j, 2, 2): rows act on u_j = (x_j, z_j).
    rot = np.stack(
        [
            np.stack([np.cos(theta), -np.sin(theta)], axis=-1),
            np.stack([np.sin(theta), np.cos(theta)], axis=-1),
        ],
        axis=-2,
    ).astype(np.float32)
    return _Network(rot, _uncoupled_start(phi, beta), (1.0 - beta) / beta,
                    math.pi / (1.0 - beta))


def nominal_period(w_sw, gait=DEFAULT_GAIT):
    """Nominal gait period pi / (w_sw (1 - duty)) (stance pi / w_st plus swing pi / w_sw):
    4 pi / w_sw for the crawl (duty 0.75), 2 pi / w_sw at duty 0.5.

    Args:
      w_sw: swing frequency, rad/s, any shape.
      gait: a name of :data:`mjx_gait.sim.gaits.TABLE`.

    Returns:
      Period in seconds, same shape. The coupled network runs about 1 % faster (see
      COUPLING_C).
    """
    return _network(gait).period / w_sw


def stance_mask(z):
    """Stance (paw on the ground) where the oscillator's z >= 0, swing where z < 0.

    Args:
      z: oscillator z, any shape (e.g. ``oscillator_states(...)[..., 1]``, (n, 4)).

    Returns:
      Boolean array, same shape, True in stance.
    """
    return z >= 0


def _uncoupled_start(phi, beta):
    """Closed-form start (4, 2): each leg phi[i] of a period behind LF on the r = 1 cycle.

    LF sits at angle 0 (start of stance). In the sharp-switch limit a leg at time-phase p (in
    periods after the start of stance) has angle pi p / beta in stance and
    pi + pi (p - beta) / (1 - beta) in swing.
    """
    p = np.mod(-phi, 1.0)
    angle = np.where(p < beta, np.pi * p / beta, np.pi + np.pi * (p - beta) / (1.0 - beta))
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1).astype(np.float32)


def _field(u, w_sw, ratio, couple, coupling_c=COUPLING_C):
    """The Hopf network's time derivative of u (4, 2) = per-leg (x, z) at swing frequency w_sw,
    stance/swing frequency ratio `ratio`, and the coupling term ``couple(u)`` (4, 2),
    sum_{j != i} [R(theta_ij) u_j - u_i], scaled by coupling_c x w_sw."""
    x, z = u[:, 0], u[:, 1]
    r2 = x * x + z * z
    w_st = w_sw * ratio
    w = w_st * jax.nn.sigmoid(B * z) + w_sw * jax.nn.sigmoid(-B * z)
    coupling = couple(u)
    k = coupling_c * w_sw
    radial = ALPHA * (1.0 - r2)
    dx = radial * x - w * z + k * coupling[:, 0]
    dz = radial * z + w * x + k * coupling[:, 1]
    return jnp.stack([dx, dz], axis=-1)


def _derivative(u, w_sw, gait=DEFAULT_GAIT):
    """Time derivative of the network state u (4, 2) = per-leg (x, z), at swing frequency w_sw."""
    net = _network(gait)
    # sum_{j != i} [R(theta_ij) u_j - u_i]; the j = i term is zero, so sum over all j.
    return _field(u, w_sw, net.ratio,
                  lambda v: jnp.einsum("ijab,jb->ia", net.rot, v) - _NUM_LEGS * v)


def _euler_step(u, w_sw, dt, gait=DEFAULT_GAIT):
    return u + dt * _derivative(u, w_sw, gait)


class TracedGait(NamedTuple):
    """A gait family as traced data (the closed loop's transition between families,
    docs/closed-loop.md#switching-across-gait-families): ``phases`` (..., 4) lift-off lags
    behind LF in periods (LF, RF, LH, RH), ``duty`` (...) the stance share. The static path
    (a gait name, :func:`_network`) is untouched; this one computes the coupling rotations
    and the stance/swing ratio from the arrays inside every Euler step."""

    phases: jax.Array
    duty: jax.Array


def traced_gait(gait, dtype=jnp.float32):
    """The :class:`TracedGait` of a gait name of :data:`mjx_gait.sim.gaits.TABLE`."""
    phases, duty = gaits_lib.TABLE[gait]
    return TracedGait(jnp.asarray(phases, dtype), jnp.asarray(duty, dtype))


def _traced_derivative(u, w_sw, gait: TracedGait, coupling_c=COUPLING_C):
    """`_derivative` with the gait as data: theta_ij = 2 pi (phi_j - phi_i) and
    w_st / w_sw = (1 - duty) / duty from ``gait`` (traced); ``coupling_c`` (may be traced) in
    place of COUPLING_C. With a table gait's arrays and COUPLING_C this is `_derivative` up to
    float32 rounding of the rotations (they are computed in float32 here, in float64 there)."""
    phi = gait.phases.astype(u.dtype)
    theta = (2.0 * np.pi) * (phi[None, :] - phi[:, None])
    c, s = jnp.cos(theta), jnp.sin(theta)
    duty = gait.duty.astype(u.dtype)

    def couple(v):  # sum_j R(theta_ij) u_j - 4 u_i, R = [[c, -s], [s, c]]
        x, z = v[:, 0], v[:, 1]
        cx = jnp.sum(c * x[None, :] - s * z[None, :], axis=1) - _NUM_LEGS * x
        cz = jnp.sum(s * x[None, :] + c * z[None, :], axis=1) - _NUM_LEGS * z
        return jnp.stack([cx, cz], axis=-1)

    return _field(u, w_sw, (1.0 - duty) / duty, couple, coupling_c)


def _traced_euler_step(u, w_sw, dt, gait: TracedGait, coupling_c=COUPLING_C):
    return u + dt * _traced_derivative(u, w_sw, gait, coupling_c)


def locked_state(w_sw, gait=DEFAULT_GAIT):
    """Phase-locked network state at which every trajectory starts.

    The closed-form uncoupled start (each leg PHASES[i] of a period behind LF, LF at the start
    of its stance) pre-integrated for TRANSIENT_PERIODS nominal periods with
    TRANSIENT_STEPS_PER_PERIOD Euler steps each (step (4 pi / w_sw) / TRANSIENT_STEPS_PER_PERIOD).

    Args:
      w_sw: scalar swing frequency, rad/s (traced is fine).
      gait: a name of :data:`mjx_gait.sim.gaits.TABLE` (its phases, duty and period).

    Returns:
      (4, 2) per-leg (x, z), legs (LF, RF, LH, RH); LF is near the start of its stance.
    """
    w_sw = jnp.asarray(w_sw)
    dtype = jnp.promote_types(w_sw.dtype, jnp.float32)
    w_sw = w_sw.astype(dtype)
    dt = nominal_period(w_sw, gait) / TRANSIENT_STEPS_PER_PERIOD
    u0 = jnp.asarray(_network(gait).start, dtype=dtype)
    return lax.fori_loop(
        0,
        TRANSIENT_PERIODS * TRANSIENT_STEPS_PER_PERIOD,
        lambda _, u: _euler_step(u, w_sw, dt, gait),
        u0,
    )


def states_to_targets(states, genome, knee_swing_deg=KNEE_SWING_DEG, knee_lift=KNEE_LIFT):
    """Map oscillator states to joint targets (the output map of ``joint_targets``).

    Args:
      states: (..., 4, 2) per-leg (x, z), legs (LF, RF, LH, RH).
      genome: (7,) (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw), degrees x 6, rad/s.
      knee_swing_deg: knee flexion at mid-swing (z = -1), degrees, for ``knee_lift="fixed"``.
      knee_lift: "amplitude" (flexion at mid-swing = the pair's A / 2) or "fixed"
        (``knee_swing_deg``); see KNEE_LIFT.

    Returns:
      (..., 4, 2) targets in degrees, Sony signs, joints (hip, knee):
      fore hip O_FL + (A_FL/2) x, hind hip O_HL - (A_HL/2) x, knee K + lift max(-z, 0).
    """
    check_knee_lift(knee_lift)
    genome = _as_genome(genome)
    amp = genome[_A][_PAIR].astype(states.dtype)
    knee0 = genome[_K][_PAIR].astype(states.dtype)
    offset = genome[_O][_PAIR].astype(states.dtype)
    x, z = states[..., 0], states[..., 1]
    hip = offset + _HIP_SIGN * (0.5 * amp) * x
    lift = 0.5 * amp if knee_lift == "amplitude" else knee_swing_deg
    knee = knee0 + lift * jnp.maximum(-z, 0.0)
    return jnp.stack([hip, knee], axis=-1)


def _as_genome(genome):
    genome = jnp.asarray(genome)
    if genome.shape != (NUM_GENES,):
        raise ValueError(
            f"genome must have shape ({NUM_GENES},) = (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw); "
            f"got {genome.shape} (use batch_joint_targets or jax.vmap for a batch)"
        )
    return genome.astype(jnp.promote_types(genome.dtype, jnp.float32))


def _num_steps(duration_s, dt_s):
    if not (isinstance(duration_s, numbers.Real) and isinstance(dt_s, numbers.Real)):
        raise TypeError("duration_s and dt_s must be Python numbers (static under jit)")
    if not (dt_s > 0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s must be a positive finite number of seconds; got {dt_s}")
    n = round(duration_s / dt_s)
    if n < 1:
        raise ValueError(f"duration_s={duration_s} is shorter than one step of dt_s={dt_s}")
    return n


def _rollout(genome, duration_s, dt_s, stride, out_fn, gaits=(DEFAULT_GAIT,), index=None):
    """Scan the network from its locked state; emit out_fn(state) every ``stride`` Euler steps.

    Row m is the state after m * stride steps of dt_s (row 0: the locked state), for
    m = 0 .. ceil(n / stride) - 1 with n = round(duration_s / dt_s), i.e. rows [::stride] of the
    stride-1 trajectory. The stride-1 trajectory itself is never materialised. ``gaits``
    (static names): one network each, integrated side by side; out_fn sees the one at
    ``index`` (a traced int; None: the only one).
    """
    if not (isinstance(stride, numbers.Integral) and not isinstance(stride, bool) and stride >= 1):
        raise ValueError(f"stride must be a positive int; got {stride!r}")
    genome = _as_genome(genome)
    n = _num_steps(duration_s, dt_s)
    num_rows = -(-n // stride)
    w_sw = genome[_W]
    dt = jnp.asarray(dt_s, genome.dtype)

    def step(us):
        return tuple(_euler_step(u, w_sw, dt, g) for u, g in zip(us, gaits))

    def advance(us):
        if stride == 1:
            return step(us)
        return lax.fori_loop(0, stride, lambda _, vs: step(vs), us)

    def row(us, _):
        return advance(us), out_fn(us[0] if index is None else lax.select_n(index, *us))

    start = tuple(locked_state(w_sw, g) for g in gaits)
    _, rows = lax.scan(row, start, None, length=num_rows)
    return rows


def oscillator_states(genome, duration_s, dt_s=1e-3, gait=DEFAULT_GAIT):
    """Per-leg oscillator states (x, z), one row per dt, starting phase-locked.

    Args:
      genome: (7,) (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw); only w_sw (rad/s) matters.
      duration_s: seconds, static (a Python number).
      dt_s: Euler step, seconds, static.
      gait: a name of :data:`mjx_gait.sim.gaits.TABLE`, static.

    Returns:
      (n, 4, 2) float array, n = round(duration_s / dt_s); row i is the state at t = i dt_s,
      legs (LF, RF, LH, RH), last axis (x, z), dimensionless (unit limit cycle).
    """
    return _rollout(genome, duration_s, dt_s, 1, lambda u: u, (gait,))


def joint_targets(genome, duration_s, dt_s=1e-3, knee_swing_deg=KNEE_SWING_DEG,
                  knee_lift=KNEE_LIFT, gait=DEFAULT_GAIT):
    """Open-loop CPG joint targets of one genome, one row per dt, starting phase-locked.

    Jit with ``static_argnames=("duration_s", "dt_s")``; vmappable over genomes.

    Args:
      genome: (7,) (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw), degrees x 6 and rad/s.
      duration_s: seconds, static (a Python number).
      dt_s: Euler step, seconds, static.
      knee_swing_deg: knee flexion at mid-swing, degrees (may be traced), if knee_lift "fixed".
      knee_lift: "fixed" or "amplitude" (static); see KNEE_LIFT.
      gait: a name of :data:`mjx_gait.sim.gaits.TABLE`, static.

    Returns:
      (n, 4, 2) joint angles in degrees, Sony signs, n = round(duration_s / dt_s), row i at
      t = i dt_s; legs (LF, RF, LH, RH), joints (hip J1, knee J3). See the module docstring for
      the map from oscillator states.
    """
    genome = _as_genome(genome)
    return _rollout(
        genome, duration_s, dt_s, 1,
        lambda u: states_to_targets(u, genome, knee_swing_deg, knee_lift), (gait,)
    )


@functools.partial(jax.jit,
                   static_argnames=("duration_s", "dt_s", "stride", "knee_lift", "gaits"))
def batch_joint_targets(genomes, duration_s, dt_s=1e-3, stride=1, knee_swing_deg=KNEE_SWING_DEG,
                        knee_lift=KNEE_LIFT, gaits=(DEFAULT_GAIT,)):
    """Joint targets of a batch of genomes, every ``stride``-th row of the dt_s trajectory.

    The CPG runs at dt_s; only the kept rows are stored (an outer scan over output rows with
    ``stride`` Euler steps between them), so a physics step of stride * dt_s (e.g. 4 ms from a
    1 ms CPG, stride 4) costs no memory for the rows in between.

    Args:
      genomes: (N, 7) genomes (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw), degrees x 6, rad/s,
        all of gait ``gaits[0]``; or (N, 8) gait-tagged rows, the 7 genes and the row's gait as
        an index into ``gaits`` (a float holding 0, 1, ...).
      duration_s: seconds, static.
      dt_s: CPG Euler step, seconds, static.
      stride: keep every stride-th row, static positive int.
      knee_swing_deg: knee flexion at mid-swing, degrees, if knee_lift is "fixed".
      knee_lift: "fixed" or "amplitude", static; see KNEE_LIFT.
      gaits: static tuple of names of :data:`mjx_gait.sim.gaits.TABLE`. With (N, 8) rows every
        row integrates all of them side by side (len(gaits) x the CPG's work, not its memory)
        and keeps its own gait's targets: bitwise those of an (N, 7) batch of that gait alone.

    Returns:
      (N, ceil(n / stride), 4, 2) degrees, Sony signs, n = round(duration_s / dt_s); equals
      ``vmap(joint_targets)(genomes, duration_s, dt_s)[:, ::stride]``. Row m is at
      t = m * stride * dt_s.
    """
    genomes = jnp.asarray(genomes)
    if genomes.ndim != 2 or genomes.shape[-1] not in (NUM_GENES, NUM_GENES + 1):
        raise ValueError(f"genomes must have shape (N, {NUM_GENES}) or gait-tagged "
                         f"(N, {NUM_GENES + 1}); got {genomes.shape}")
    gaits = gaits_lib.check(gaits)
    tagged = genomes.shape[-1] == NUM_GENES + 1

    def one(row):
        genome = _as_genome(row[:NUM_GENES] if tagged else row)
        index = jnp.clip(row[NUM_GENES].astype(jnp.int32), 0, len(gaits) - 1) if tagged else None
        return _rollout(
            genome,
            duration_s,
            dt_s,
            stride,
            lambda u: states_to_targets(u, genome, knee_swing_deg, knee_lift),
            gaits if tagged else gaits[:1],
            index,
        )

    return jax.vmap(one)(genomes)
