"""A normalised Tchebycheff scalarisation of the three gait objectives.

The paper (Oliveira et al., eq. 2) scalarises ``m = (f_a, -f_v, -f_wsm)`` as
``max_i W_i |F_i - m_i|`` in mixed units: vibration in g next to velocity in mm/s and WSM in
mm. Vibration (~1 g) is then two orders of magnitude below the others, so any weight vector
with ``W_v`` or ``W_wsm`` > 0 ignores it. Here every objective is first scaled to [0, 1] between
an ideal point ``z*`` and a nadir point ``z_nad`` (Miettinen, *Nonlinear Multiobjective
Optimization*, 1999, §3.4; the usual normalisation of MOEA/D):

    g(x) = max_i w_i (m_i - z*_i) / (z_nad_i - z*_i)

without the paper's absolute value, so g is monotone: improving any objective never worsens
g (a gait faster than the ideal's 150 mm/s is not penalised, as it would be by eq. 2).
All points here live in the minimised space m (g, mm/s, mm); reported objective arrays are
(vibration g, velocity mm/s, wsm mm), all positive, as elsewhere in the package.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from mjx_gait.opt import scalarize
from mjx_gait.opt.scalarize import minimised  # (f_a, -f_v, -f_wsm)

# Turns reported (vibration, velocity, wsm) into m = (f_a, -f_v, -f_wsm).

DEFAULT_IDEAL = np.asarray(scalarize.PAPER_REFERENCE, np.float32).copy()
"""z* (3,) on m: (0 g, -150 mm/s, -65 mm) = the paper's reference F: no vibration, 150 mm/s,
65 mm of margin. On our model 12-s gaits stay inside it (README: 0.3-1.2 g, at most ~115 mm/s,
a standing gait ~51 mm); short evaluations can pass 150 mm/s (up to ~175 mm/s at 4 s), which
only makes the scaled velocity negative: g stays monotone."""

DEFAULT_NADIR = np.array([1.5, 0.0, 100.0], dtype=np.float32)
"""z_nad (3,) on m: (1.5 g, 0 mm/s, -100 mm of WSM): vibration of 1.5 g (above the worst upright
gaits measured, ~1.2 g), a gait that does not move forward, a COM 10 cm outside its support
polygon (the paper's WSM over the paws in contact is negative on fast gaits, -20 to -60 mm on
this model). So the three objectives span 1.5 g, 150 mm/s and 165 mm."""

MIN_SPAN = np.array([1e-2, 1.0, 1.0], dtype=np.float32)
"""Smallest ``nadir - ideal`` that :func:`estimate_ideal_nadir` returns, (g, mm/s, mm)."""


def normalized_tchebycheff(f, weights, ideal=DEFAULT_IDEAL, nadir=DEFAULT_NADIR,
                           signs=scalarize.SIGNS):
    """Normalised weighted Tchebycheff value, minimised.

    Args:
      f: objectives, shape (..., 3), (vibration g, velocity mm/s, wsm mm) as reported.
      weights: weights, shape (..., 3) (w_a, w_v, w_wsm), broadcast against ``f``.
      ideal: z* on m, shape (3,) or broadcastable (:data:`DEFAULT_IDEAL`).
      nadir: z_nad on m, shape (3,) or broadcastable, > ``ideal`` (:data:`DEFAULT_NADIR`).
      signs: (M,) the objectives' signs: any M objectives (``ideal``/``nadir`` (M,)).

    Returns:
      ``max_i w_i (m_i - ideal_i) / (nadir_i - ideal_i)`` over the objectives with
      ``w_i > 0`` (a zero weight leaves its objective out, rather than contributing a 0
      that would hide progress beyond the ideal), dimensionless, shape the broadcast of the
      leading axes; 0 at the ideal, ``max_i w_i`` at the nadir, negative only for a point
      better than the ideal in every weighted objective. NaN in, NaN out (the GA's
      :func:`mjx_gait.opt.algorithm.effective_fitness` makes that +inf). All weights 0: -inf.
    """
    ideal = jnp.asarray(ideal, jnp.float32)
    nadir = jnp.asarray(nadir, jnp.float32)
    weights = jnp.asarray(weights, jnp.float32)
    scaled = (minimised(f, signs) - ideal) / (nadir - ideal)
    return jnp.max(jnp.where(weights > 0, weights * scaled, -jnp.inf), axis=-1)


def estimate_ideal_nadir(objectives_reported, fallen=None, default_ideal=DEFAULT_IDEAL,
                         default_nadir=DEFAULT_NADIR, min_span=MIN_SPAN):
    """Ideal and nadir points from a population (e.g. the evaluated initial one).

    Over the upright gaits with finite objectives: ideal = per-objective minimum of m, nadir =
    per-objective maximum of m. With no such gait, the defaults. The nadir is raised to at
    least ``ideal + min_span`` so the scaling never divides by zero.

    Args:
      objectives_reported: (N, 3), (vibration g, velocity mm/s, wsm mm) as reported.
      fallen: optional bool (N,), True where the gait fell.
      default_ideal: (3,) on m, used when no gait is usable.
      default_nadir: (3,) on m, used when no gait is usable.
      min_span: (3,) smallest ``nadir - ideal`` (g, mm/s, mm).

    Returns:
      ``(ideal, nadir)``, each float32 (3,) on m. Pure jax.numpy (jittable).
    """
    m = minimised(objectives_reported).astype(jnp.float32)
    ok = jnp.all(jnp.isfinite(m), axis=-1)
    if fallen is not None:
        ok &= ~jnp.asarray(fallen, bool)
    any_ok = jnp.any(ok)
    lo = jnp.min(jnp.where(ok[:, None], m, jnp.inf), axis=0)
    hi = jnp.max(jnp.where(ok[:, None], m, -jnp.inf), axis=0)
    ideal = jnp.where(any_ok, lo, jnp.asarray(default_ideal, jnp.float32))
    nadir = jnp.where(any_ok, hi, jnp.asarray(default_nadir, jnp.float32))
    nadir = jnp.maximum(nadir, ideal + jnp.asarray(min_span, jnp.float32))
    return ideal, nadir
