"""Randomised worlds (domain randomisation): K perturbed copies of the robot and its floor.

A genome is scored in K worlds at once (a batch of N x K rollouts) and the optimiser sees an
aggregate over the K (`mjx_gait.evaluate`). A world perturbs four things, each drawn uniformly
and independently per world (`WorldSpec`, the config's `eval.randomize`):

  friction      [lo, hi]  the sliding friction coefficient (dimensionless) of every contact with
                          the floor: `geom_friction[:, 0]` of every colliding geom (paws, shins,
                          torso spheres and the floor), so whatever MuJoCo's mixing rule the
                          contact gets this value. The XML's is 1.0 (rubber on the floor).
  mass_scale    [lo, hi]  multiplies the trunk's mass and inertia: the `torso` body, which
                          carries the shell, head and the lumped battery (the legs' parts are
                          left alone: a payload / battery / casing change, not a bigger robot);
                          the subtree masses above it are updated so the COM sensor stays right.
  servo_scale   [lo, hi]  multiplies the 8 leg servos' stiffness kp (gainprm[0], biasprm[1])
                          and torque limit (forcerange) (a weaker or stronger servo); the
                          damping kv and the position reference are unchanged.
  roughness_mm  h (mm)    a rough floor: a height field (`model.PhysicsOptions.rough_floor_mm`,
                          2 cm grid over the walking area) whose node heights are drawn
                          uniformly in [-h, 0] mm, independently per node and world.

Solver constants derived from masses at compile time (`dof_invweight0`, ...) are the nominal
model's in every world, in both backends (as mujoco_playground's randomisers do).

The worlds are a pure function of a key (`world_key`): of (seed, generation) with
`resample: generation`, of the seed alone with `resample: fixed`. Every genome of a generation
meets the same K worlds. The same `Worlds` arrays configure the MJX model (fields batched over
K, `mjx_model_fields`) and the MuJoCo C models (one per world, `mj_models`), so both backends
roll out the same worlds.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_gait.sim import model
from mjx_gait.sim.options import AGGREGATES, FALL_RULES, RANGES, RESAMPLES, WorldSpec  # noqa: F401

#: Units of the randomised quantities (docs/robust.md).
UNITS = {"friction": "sliding friction coefficient (dimensionless)",
         "mass_scale": "x trunk mass and inertia", "servo_scale": "x servo kp and torque limit",
         "roughness_mm": "mm"}
#: fold_in constant of the world stream (ASCII "wrld"), apart from the GA's keys.
WORLD_STREAM = 0x77726C64 & 0x7FFFFFFF
TRUNK_BODY = "torso"


class Worlds(NamedTuple):
    """K worlds; a field is None when that quantity is not randomised (nominal everywhere).

    friction (K,), mass_scale (K,), servo_scale (K,): see the module docstring.
    terrain: (K, TERRAIN_NROW * TERRAIN_NCOL) normalised heights in [0, 1] (MuJoCo's
      hfield_data: 1 is z = 0, 0 is z = -h), row-major (y rows, x columns).
    """

    friction: jax.Array | None
    mass_scale: jax.Array | None
    servo_scale: jax.Array | None
    terrain: jax.Array | None


def world_key(seed: int, generation_key: jax.Array, resample: str) -> jax.Array:
    """The key of a generation's worlds: from the generation's key (itself a pure function of
    (seed, generation)) for "generation", from the seed alone for "fixed"."""
    if resample == "fixed":
        return jax.random.fold_in(jax.random.key(seed), WORLD_STREAM)
    if resample == "generation":
        return jax.random.fold_in(generation_key, WORLD_STREAM)
    raise ValueError(f"resample: must be one of {RESAMPLES}, got {resample!r}")


def draw(key: jax.Array, spec: WorldSpec) -> Worlds:
    """K worlds from `key` (pure; jittable). Each quantity has its own sub-key, so adding a
    range does not change the draws of the others."""
    k = spec.count

    def uniform(i, rng):
        if rng is None:
            return None
        u = jax.random.uniform(jax.random.fold_in(key, i), (k,), jnp.float32)
        return rng[0] + (rng[1] - rng[0]) * u

    terrain = None
    if spec.roughness_mm > 0:
        terrain = jax.random.uniform(jax.random.fold_in(key, 3),
                                     (k, model.TERRAIN_NROW * model.TERRAIN_NCOL), jnp.float32)
    return Worlds(uniform(0, spec.friction), uniform(1, spec.mass_scale),
                  uniform(2, spec.servo_scale), terrain)


@dataclasses.dataclass(frozen=True)
class Targets:
    """Indices of the randomised model entries (static, from the nominal MjModel)."""

    collide: np.ndarray  # geoms with contype or conaffinity set
    trunk: int  # the torso body
    trunk_mass: float  # its nominal mass (kg)
    trunk_ancestors: np.ndarray  # bodies whose subtree contains the trunk (itself included)
    hfield_adr: int  # start of the terrain in hfield_data (-1: no rough floor)

    @staticmethod
    def of(m: mujoco.MjModel, trunk: str = TRUNK_BODY) -> "Targets":
        """The entries of `m` the worlds change; `trunk`: the robot's trunk body
        (`Robot.trunk_body`; the ERS-7's "torso")."""
        t = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, trunk)
        if t < 0:
            raise ValueError(f"the model has no trunk body {trunk!r}")
        anc, b = [], t
        while True:
            anc.append(b)
            if b == 0:
                break
            b = int(m.body_parentid[b])
        hid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_HFIELD, model.TERRAIN_NAME)
        return Targets(collide=np.flatnonzero(m.geom_contype | m.geom_conaffinity),
                       trunk=t, trunk_mass=float(m.body_mass[t]),
                       trunk_ancestors=np.asarray(anc),
                       hfield_adr=int(m.hfield_adr[hid]) if hid >= 0 else -1)


def world_fields(xp, base: dict, w: Worlds, t: Targets) -> dict:
    """The perturbed model fields of one world (`w` with scalar entries), numpy or jax.numpy.

    `base` holds the nominal arrays of the fields touched; returns only the changed ones."""
    at = (lambda a, idx, v: a.at[idx].set(v)) if xp is jnp else _np_set
    out = {}
    if w.friction is not None:
        out["geom_friction"] = at(base["geom_friction"], (t.collide, 0), w.friction)
    if w.mass_scale is not None:
        s = w.mass_scale
        out["body_mass"] = at(base["body_mass"], t.trunk, t.trunk_mass * s)
        out["body_inertia"] = at(base["body_inertia"], t.trunk, base["body_inertia"][t.trunk] * s)
        sub = base["body_subtreemass"]
        out["body_subtreemass"] = at(sub, t.trunk_ancestors,
                                     sub[t.trunk_ancestors] + (s - 1.0) * t.trunk_mass)
    if w.servo_scale is not None:
        s = w.servo_scale
        gain, bias = base["actuator_gainprm"], base["actuator_biasprm"]
        out["actuator_gainprm"] = at(gain, (slice(None), 0), gain[:, 0] * s)
        out["actuator_biasprm"] = at(bias, (slice(None), 1), bias[:, 1] * s)
        out["actuator_forcerange"] = base["actuator_forcerange"] * s
    if w.terrain is not None:
        n = w.terrain.shape[-1]
        out["hfield_data"] = at(base["hfield_data"], slice(t.hfield_adr, t.hfield_adr + n),
                                w.terrain.astype(base["hfield_data"].dtype))
    return out


def _np_set(a, idx, v):
    a = np.array(a, copy=True)
    a[idx] = v
    return a


FIELDS = ("geom_friction", "body_mass", "body_inertia", "body_subtreemass", "actuator_gainprm",
          "actuator_biasprm", "actuator_forcerange", "hfield_data")


def mj_models(m: mujoco.MjModel, worlds, targets: Targets | None = None) -> list:
    """One MjModel per world (copies of `m`, float64), for `mujoco.rollout`'s list of models.

    `worlds`: a `Worlds` of numpy (or jax) arrays with a leading K axis."""
    targets = targets or Targets.of(m)
    worlds = Worlds(*(None if a is None else np.asarray(a, np.float64) for a in worlds))
    k = next(len(a) for a in worlds if a is not None) if any(
        a is not None for a in worlds) else 1
    base = {f: np.asarray(getattr(m, f)).reshape(getattr(m, f).shape) for f in FIELDS}
    out = []
    for i in range(k):
        mi = copy.deepcopy(m)
        one = Worlds(*(None if a is None else a[i] for a in worlds))
        for name, value in world_fields(np, base, one, targets).items():
            getattr(mi, name)[...] = np.asarray(value).reshape(getattr(mi, name).shape)
        out.append(mi)
    return out


def mjx_model_fields(mx, worlds: Worlds, targets: Targets):
    """The MJX model with the randomised fields batched over K, and its vmap in_axes.

    Returns (model, in_axes): `model` is `mx` with each perturbed field replaced by a (K, ...)
    array; `in_axes` is the same pytree with 0 at those fields and None elsewhere (the rest is
    shared by every world), as mujoco_playground's domain randomisation does.
    """
    base = {f: getattr(mx, f) for f in FIELDS}
    batched = jax.vmap(lambda w: world_fields(jnp, base, w, targets))(worlds)
    in_axes = jax.tree.map(lambda _: None, mx)
    in_axes = in_axes.tree_replace({f: 0 for f in batched})
    return mx.tree_replace(batched), in_axes
