"""The paper's three objectives (and fall detection) from rollout samples.

Oliveira, Santos, Costa, Rocha, Ferreira, "Multiobjective Optimization of a Quadruped Robot
Locomotion using a Genetic Algorithm": vibration f_a (minimise), forward velocity f_v and wide
stability margin f_WSM (maximise), each measured over the evaluation sampled every 30 ms.

Units reported: vibration in g (accelerometer m/s^2 / 9.81), velocity in mm/s, WSM in mm.
All functions are pure JAX and work on any leading batch shape.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

OBJECTIVES = ("vibration", "velocity", "wsm")
G = 9.81  # m/s^2 per g

#: A sample whose torso origin (hip-axis height, nominally ~0.146 m) is below this has fallen:
#: the torso's collision spheres (r 0.062-0.064 m) are then about to touch the floor.
FALL_HEIGHT_M = 0.07
#: A sample whose torso is tilted more than this from upright (roll or pitch combined) has fallen.
FALL_TILT_DEG = 45.0
#: A paw with at least this normal force (N) counts as in contact.
CONTACT_FORCE_N = 0.05


class Objectives(NamedTuple):
    """Per-evaluation results; every field has the batch shape (...)."""

    vibration: jax.Array  # g: std(a_x) + std(a_y) + std(a_z) over the samples
    velocity: jax.Array  # mm/s: forward COM displacement / duration
    wsm: jax.Array  # mm: time mean of the signed COM-to-hull distance
    wsm_min: jax.Array  # mm: its minimum over the samples
    fallen: jax.Array  # bool: torso too low or too tilted at any sample
    max_tilt_deg: jax.Array  # degrees: largest torso tilt from upright
    min_height_m: jax.Array  # m: lowest torso-origin height
    lateral_mm: jax.Array  # mm: sideways COM drift (left positive) over the run
    stance_slip: jax.Array  # mm/s: mean horizontal paw speed while a paw is in contact
    contact_fraction: jax.Array  # (..., 4): share of samples each paw is in contact

    def stacked(self) -> jax.Array:
        """(..., 3) array (vibration, velocity, wsm), the order of OBJECTIVES."""
        return jnp.stack([self.vibration, self.velocity, self.wsm], axis=-1)


def _cross(o, a, b):
    """z of (a - o) x (b - o) for (..., 2) points."""
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


def _segment_distance(p, a, b):
    """Distance from points p to segments [a, b], all (..., 2)."""
    ab = b - a
    t = jnp.sum((p - a) * ab, -1) / jnp.maximum(jnp.sum(ab * ab, -1), 1e-18)
    t = jnp.clip(t, 0.0, 1.0)
    return jnp.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
_OTHERS = ((2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1))
_TRIANGLES = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))


def stability_margin(feet_xy: jax.Array, com_xy: jax.Array) -> jax.Array:
    """Signed distance from the COM ground projection to the convex hull of 4 paw projections.

    The hull of 4 points is a triangle or a quadrilateral, whatever the paws' order. A segment
    between two paws is a hull edge when the other two paws lie on one side of its line; the
    distance to the hull boundary is the smallest distance to a hull edge, positive when the COM
    is inside the hull (inside one of the 4 triangles of the paws), negative outside.

    Args:
      feet_xy: (..., 4, 2) paw positions on the ground plane, any unit (metres in mjx_gait).
      com_xy: (..., 2) COM ground projection, same unit.

    Returns:
      (...) signed margin, same unit as the inputs.
    """
    feet_xy = jnp.asarray(feet_xy)
    com_xy = jnp.asarray(com_xy)
    scale = jnp.max(jnp.abs(feet_xy), axis=(-2, -1)) + 1.0
    eps = 1e-9 * scale * scale
    dists = []
    for (i, j), (k, m) in zip(_PAIRS, _OTHERS):
        a, b = feet_xy[..., i, :], feet_xy[..., j, :]
        ck = _cross(a, b, feet_xy[..., k, :])
        cm = _cross(a, b, feet_xy[..., m, :])
        is_edge = (ck * cm >= -eps) | (jnp.abs(ck) <= eps) | (jnp.abs(cm) <= eps)
        d = _segment_distance(com_xy, a, b)
        dists.append(jnp.where(is_edge, d, jnp.inf))
    dist = jnp.min(jnp.stack(dists, -1), -1)
    inside = jnp.zeros(dist.shape, bool)
    for i, j, k in _TRIANGLES:
        a, b, c = feet_xy[..., i, :], feet_xy[..., j, :], feet_xy[..., k, :]
        c1, c2, c3 = _cross(a, b, com_xy), _cross(b, c, com_xy), _cross(c, a, com_xy)
        inside |= ((c1 >= 0) & (c2 >= 0) & (c3 >= 0)) | ((c1 <= 0) & (c2 <= 0) & (c3 <= 0))
    return jnp.where(inside, dist, -dist)


def _rotate_to_world(quat, v):
    """Rotates body-frame vectors v (..., 3) by unit quaternions (..., 4) (w, x, y, z)."""
    w, xyz = quat[..., :1], quat[..., 1:]
    t = 2.0 * jnp.cross(xyz, v)
    return v + w * t + jnp.cross(xyz, t)


def compute(samples: dict, sample_period_s: float) -> Objectives:
    """Objectives from rollout samples.

    Args:
      samples: fields of `model.FIELD_SHAPES` with shape (..., K + 1, *field_shape): the state at
        the start of the gait (sample 0) and every `sample_period_s` after it. Positions in m,
        accelerometer in m/s^2 (torso frame), touch in N.
      sample_period_s: time between samples (s), nominally 0.030.

    Returns:
      Objectives with batch shape (...).
    """
    acc = samples["accelerometer"]
    com = samples["com"]
    quat = samples["torso_quat"]
    paws = samples["paw_pos"]
    touch = samples["touch"]
    height = samples["torso_pos"][..., 2]
    duration_s = (acc.shape[-2] - 1) * sample_period_s

    vibration = jnp.sum(jnp.std(acc, axis=-2), axis=-1) / G

    # Forward = the torso's +x at the start of the gait, projected on the ground.
    ex = jnp.broadcast_to(jnp.array([1.0, 0.0, 0.0], quat.dtype), quat.shape[:-2] + (3,))
    heading = _rotate_to_world(quat[..., 0, :], ex)[..., :2]
    heading = heading / jnp.maximum(jnp.linalg.norm(heading, axis=-1, keepdims=True), 1e-9)
    left = jnp.stack([-heading[..., 1], heading[..., 0]], -1)
    disp = com[..., -1, :2] - com[..., 0, :2]
    velocity = 1e3 * jnp.sum(disp * heading, -1) / duration_s
    lateral = 1e3 * jnp.sum(disp * left, -1)

    margin = 1e3 * stability_margin(paws[..., :2], com[..., :2])
    ez = jnp.broadcast_to(jnp.array([0.0, 0.0, 1.0], quat.dtype), quat.shape[:-1] + (3,))
    up_z = _rotate_to_world(quat, ez)[..., 2]
    tilt_deg = jnp.degrees(jnp.arccos(jnp.clip(up_z, -1.0, 1.0)))
    fallen = jnp.any(height < FALL_HEIGHT_M, -1) | jnp.any(tilt_deg > FALL_TILT_DEG, -1)

    contact = touch > CONTACT_FORCE_N
    both = contact[..., 1:, :] & contact[..., :-1, :]  # (..., K, 4): in contact across a period
    paw_speed = 1e3 * jnp.linalg.norm(jnp.diff(paws[..., :2], axis=-3), axis=-1) / sample_period_s
    slip = jnp.sum(paw_speed * both, (-2, -1)) / jnp.maximum(jnp.sum(both, (-2, -1)), 1)

    return Objectives(
        vibration=vibration,
        velocity=velocity,
        wsm=jnp.mean(margin, -1),
        wsm_min=jnp.min(margin, -1),
        fallen=fallen,
        max_tilt_deg=jnp.max(tilt_deg, -1),
        min_height_m=jnp.min(height, -1),
        lateral_mm=lateral,
        stance_slip=slip,
        contact_fraction=jnp.mean(contact, -2),
    )
