"""MuJoCo Warp through MJX (`physics.backend: warp`): buffer sizes, overflow checks, set-up.

MuJoCo Warp keeps one contact buffer for the whole batch (`naconmax`, across worlds) and a
constraint buffer per world (`njmax`), both fixed before tracing. `contact_capacity` sizes them
from the model; `widen` gives a one-world initial state the contact buffer of a batch; every
step's overflow flags are OR-ed over a rollout and `checked` turns an overflow into NaN samples
and a `ContactOverflowError` (docs/design.md#mujoco-warp). Used by `mjx_gait.sim.physics`.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_gait.sim import checks

if TYPE_CHECKING:  # annotations only: physics imports mujoco.mjx when an MJX backend runs
    from mujoco import mjx


class ContactOverflowError(RuntimeError):
    """MuJoCo Warp ran out of contact or constraint buffer: a contact would have been dropped."""


#: Most contacts one geom pair of these types can make (MuJoCo's and MuJoCo Warp's colliders
#: against a plane or height field); types not listed count `_CONTACTS_OTHER`.
_CONTACTS_PER_PAIR = {mujoco.mjtGeom.mjGEOM_SPHERE: 1, mujoco.mjtGeom.mjGEOM_ELLIPSOID: 1,
                      mujoco.mjtGeom.mjGEOM_CAPSULE: 2, mujoco.mjtGeom.mjGEOM_CYLINDER: 4,
                      mujoco.mjtGeom.mjGEOM_BOX: 8}
_CONTACTS_OTHER = 8
#: Constraint rows of one contact of condim 3: 4 in MuJoCo's pyramidal cone, 3 in the elliptic.
_ROWS_PER_CONTACT = 4
#: Per-world contact capacity for a height-field floor: several contacts per geom
#: (MuJoCo Warp's hfield collider makes up to this many per pair).
_CONTACTS_HFIELD = 8


def contact_capacity(m: mujoco.MjModel) -> tuple[int, int]:
    """(contacts, constraint rows) one world can need at most, from the model's geoms.

    Every pair the collision filter admits (contype/conaffinity, not excluded, not the same
    body) counts the most contacts its types can make; rows are `_ROWS_PER_CONTACT` a contact
    plus one per limited joint and per equality (6). Used to size MuJoCo Warp's buffers so that
    no contact can be dropped; `rollout_batch` still checks its overflow flags.
    """
    contacts = 0
    for i in range(m.ngeom):
        for j in range(i + 1, m.ngeom):
            bi, bj = m.geom_bodyid[i], m.geom_bodyid[j]
            if bi == bj or not ((m.geom_contype[i] & m.geom_conaffinity[j])
                                or (m.geom_contype[j] & m.geom_conaffinity[i])):
                continue
            if m.body_weldid[bi] == m.body_weldid[bj]:
                continue
            types = {int(m.geom_type[i]), int(m.geom_type[j])}
            other = types - {int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD)}
            if int(mujoco.mjtGeom.mjGEOM_HFIELD) in types:
                contacts += _CONTACTS_HFIELD
            elif len(other) == 1 and len(types) == 2:
                contacts += _CONTACTS_PER_PAIR.get(next(iter(other)), _CONTACTS_OTHER)
            else:
                contacts += _CONTACTS_OTHER
    rows = _ROWS_PER_CONTACT * contacts + int(np.sum(m.jnt_limited)) + 6 * m.neq
    return max(contacts, 1), max(rows, 1)



def check_warp() -> None:
    """Raises `checks.MissingDependency` (one line: what to install) unless MJX's Warp
    implementation can be imported."""
    checks.require("warp", "physics.backend: warp")
    from mujoco.mjx import warp as mjx_warp

    if not mjx_warp.WARP_INSTALLED:
        raise checks.MissingDependency(checks.missing("physics.backend: warp", "warp"))
    warp = mjx_warp.warp
    warp.config.log_level = max(warp.config.log_level, warp.LOG_WARNING)  # start, builds: stdout


def graph_mode(name: str):
    from mujoco.mjx.warp import types as warp_types

    modes = {"jax": "JAX", "warp": "WARP", "none": "NONE"}
    if name not in modes or not hasattr(warp_types.GraphMode, modes[name]):
        raise ValueError(f"warp_graph: must be one of {sorted(modes)}, got {name!r}")
    return getattr(warp_types.GraphMode, modes[name])


def _buffer_overflow_bits() -> int:
    """MuJoCo Warp's overflow flags that mean a full buffer (a dropped contact or constraint),
    not the solver's iteration limits or a bad acceleration."""
    from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType

    bits = 0
    for flag in OverflowType:
        if flag.name not in ("NONE", "ALL", "ITERATIONS", "LS_ITERATIONS", "BADQACC"):
            bits |= int(flag)
    return bits


def quiet(mx: mjx.Model) -> mjx.Model:
    """The Warp model with MuJoCo Warp's printed overflow warnings off: buffer overflows are
    checked and reported by `rollout_batch`; the solver's iteration limit is normal here (the
    model's 3 iterations, as MuJoCo C runs it)."""
    opt = mx.opt.replace(_impl=mx.opt._impl.replace(warn_overflow=0))
    return mx.replace(opt=opt)


def is_warp(d: mjx.Data) -> bool:
    return type(d._impl).__name__ == "DataWarp"


def widen(d0: mjx.Data, worlds: int) -> mjx.Data:
    """A Warp initial state (buffers for one world) with contact buffers for `worlds` worlds.

    MuJoCo Warp keeps one contact buffer for the whole batch (`naconmax` across worlds); the
    new rows take the value of the existing ones (0, or -1 for addresses). JAX data: unchanged.
    """
    if not is_warp(d0) or worlds == 1:
        return d0
    impl = d0._impl
    per_world = impl.naconmax
    new = {}
    for f in dataclasses.fields(impl):
        a = getattr(impl, f.name)
        if f.name.startswith("contact__") and getattr(a, "ndim", 0) and a.shape[0] == per_world:
            new[f.name] = jnp.broadcast_to(a[:1], (per_world * worlds,) + a.shape[1:])
    impl = dataclasses.replace(impl, naconmax=per_world * worlds, naccdmax=per_world * worlds,
                               **new)
    return d0.replace(_impl=impl)


def _shared_fields() -> frozenset:
    """The fields of a Warp state that a batch shares (no world axis): the contact buffer and
    its counters, from the table MJX's own Warp vmap rule reads (mujoco-mjx 4.1)."""
    from mujoco.mjx.warp import types as warp_types

    return frozenset(n for n, has_axis in warp_types._BATCH_DIM["Data"].items() if not has_axis)


def batched(d0: mjx.Data, shape: tuple[int, ...]) -> tuple[mjx.Data, list]:
    """The initial state of a batch of `shape` worlds, and its leaves' vmap axes (0, or None for
    a leaf without the batch axes; `jax.tree.leaves` order).

    JAX data: every field broadcast to the batch. Warp data: the per-world fields broadcast,
    the contact buffer widened to the whole batch (`widen`) and shared, as MuJoCo Warp's own
    vmap rule keeps it (axis None)."""
    d0 = widen(d0, int(np.prod(shape)))
    shared = _shared_fields() if is_warp(d0) else frozenset()
    leaves, tree = jax.tree_util.tree_flatten_with_path(d0)
    axes = [None if getattr(path[-1], "name", None) in shared else 0 for path, _ in leaves]
    d = [x if a is None else jnp.broadcast_to(x, shape + x.shape)
         for (_, x), a in zip(leaves, axes)]
    return tree.unflatten(d), axes


def overflowed(d: mjx.Data) -> jax.Array:
    """Warp: whether this world's step ran out of a buffer (MuJoCo Warp's overflow flags, or
    more contacts than the buffer holds); JAX data: False."""
    if not is_warp(d):
        return jnp.zeros((), bool)
    return (jnp.any((d._impl.overflow & _buffer_overflow_bits()) != 0)
            | jnp.any(d._impl.nacon > d._impl.naconmax))


def _raise_overflow(flags) -> None:
    flags = np.asarray(flags)
    if flags.any():
        raise ContactOverflowError(
            f"MuJoCo Warp contact/constraint buffer overflow in {int(flags.sum())} of "
            f"{flags.size} rollouts: a contact would have been dropped (physics.contact_buffer "
            "scales the buffers)")



def checked(sensors: jax.Array, bad: jax.Array) -> jax.Array:
    """Sensor data with every overflowed rollout set to NaN (never selected), and a host
    callback that raises `ContactOverflowError` when any overflowed (Warp only)."""
    jax.debug.callback(_raise_overflow, bad)
    mask = bad.reshape(bad.shape + (1,) * (sensors.ndim - bad.ndim))
    return jnp.where(mask, jnp.nan, sensors)



def warp_available() -> bool:
    """Whether MJX's Warp implementation imports (warp-lang installed)."""
    try:
        check_warp()
    except (ImportError, RuntimeError):
        return False
    return True
