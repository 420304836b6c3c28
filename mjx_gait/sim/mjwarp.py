"""MuJoCo Warp (`physics.backend: warp`): buffer sizes and the overflow error.

MuJoCo Warp keeps one contact buffer for the whole batch (`naconmax`, across worlds) and a
constraint buffer per world (`njmax`), both fixed before the rollout. `contact_capacity` sizes
them from the model; `warpsim` checks MuJoCo Warp's overflow flags after every rollout and
turns an overflow into a `ContactOverflowError` (docs/design.md#mujoco-warp). Imports neither
MJX nor Warp: the command line reads it before either loads.
"""

from __future__ import annotations

import mujoco
import numpy as np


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
    no contact can be dropped; `WarpSim.rollout` still checks its overflow flags.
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
