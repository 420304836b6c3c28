"""The legs' sagittal geometry of the closed loop's posture terms: each leg's side, the paw's
depth below the hip for hip / knee angles, and the knee that keeps that depth over the hip
sweep (`LoopOptions.paw_height`), of the loop's robot (`LoopOptions.robot`). Degrees in,
metres out.
"""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np

from mjx_gait.sim import model


# Side of each leg (LF, RF, LH, RH): +1 left, -1 right; +1 fore, -1 hind.
LEFT = np.array([1.0, -1.0, 1.0, -1.0], np.float32)
FORE = np.array([1.0, 1.0, -1.0, -1.0], np.float32)


def _leg_geometry(robot=None):
    """Per leg (4,): the knee's and the paw's offsets (x, z) in the thigh / shin frames (m), and
    the signs s_hip, s_knee that turn the CPG's (Sony's) joint angles into rotations about -y
    of the robot's model (`robot`: a `sim.robot.Robot`; None: the default robot, the ERS-7,
    whose s is +1 fore, -1 hind for both joints). Read from the robot's prepared model:
    robot.yaml's joints (the thigh: the hip joint's body, the shin: the knee joint's), paws and
    signs, and the joints' axes (s = -sign x axis_y)."""
    return _geometry(model.robot_of(model.PhysicsOptions()) if robot is None else robot)


@functools.lru_cache(maxsize=8)
def _geometry(robot):
    from mjx_gait.sim import robotmjcf
    m = robotmjcf.spec(robot).compile()  # the prepared model (`model.load`'s, no variants)
    thigh, paw, s_hip, s_knee = [], [], [], []
    for leg, (hip, knee), (sh, sk), geom in zip(model.LEGS, robot.joints, robot.signs,
                                                robot.paw_geoms):
        jh, jk = m.joint(hip).id, m.joint(knee).id
        g = m.geom(geom).id
        upper, shin = m.jnt_bodyid[jh], m.jnt_bodyid[jk]
        if m.body_parentid[shin] != upper or m.geom_bodyid[g] != shin:
            raise ValueError(f"robot {robot.name!r}: leg {leg}'s knee joint's body must be a "
                             f"child of its hip joint's, and its paw geom on it (the loop's "
                             f"leg geometry, loop/legs.py)")
        for j in (jh, jk):
            if abs(abs(m.jnt_axis[j][1]) - 1.0) > 1e-6:
                raise ValueError(f"robot {robot.name!r}: joint {m.joint(j).name!r} must turn "
                                 f"about the y axis (the loop's sagittal leg geometry)")
        thigh.append(m.body_pos[shin][[0, 2]] + m.jnt_pos[jk][[0, 2]] - m.jnt_pos[jh][[0, 2]])
        paw.append(m.geom_pos[g][[0, 2]] - m.jnt_pos[jk][[0, 2]])
        s_hip.append(-sh * m.jnt_axis[jh][1])
        s_knee.append(-sk * m.jnt_axis[jk][1])
    f32 = functools.partial(np.array, dtype=np.float32)
    return f32(thigh), f32(paw), f32(s_hip), f32(s_knee)


def paw_depth(hip_deg, knee_deg, robot=None):
    """Depth (m) of each paw below its hip axis (4,) for hip / knee angles (..., 4) degrees
    (the CPG's signs), the trunk level, in the sagittal plane of the robot's leg
    (`_leg_geometry`; robot None: the ERS-7)."""
    t, p, sh, sk = _leg_geometry(robot)
    h, k = jnp.radians(hip_deg) * sh, jnp.radians(knee_deg) * sk
    px = t[:, 0] + p[:, 0] * jnp.cos(k) - p[:, 1] * jnp.sin(k)
    pz = t[:, 1] + p[:, 0] * jnp.sin(k) + p[:, 1] * jnp.cos(k)
    return -(px * jnp.sin(h) + pz * jnp.cos(h))



def paw_height_knee(hip_deg, offset, knee0, robot=None):
    """The knee (degrees, (4,)) that puts the paw, at hip angle hip_deg, as deep below the hip
    as it is in the middle of the sweep (hip O, knee K): the paws' reach changes by 3-4 cm over
    a wide sweep with a fixed knee (docs/fidelity.md), this keeps it level, the knee flexing
    where the leg reaches deeper and extending where it reaches less. Closed form: the depth
    is c0 - (a cos k + b sin k) in the (signed) knee angle k; the root nearer K is taken.
    `robot`: whose legs (None: the ERS-7)."""
    t, p, sh, s = _leg_geometry(robot)
    target = paw_depth(offset, knee0, robot)
    h = jnp.radians(hip_deg) * sh
    c0 = -(t[:, 0] * jnp.sin(h) + t[:, 1] * jnp.cos(h))
    a = p[:, 0] * jnp.sin(h) + p[:, 1] * jnp.cos(h)
    b = p[:, 0] * jnp.cos(h) - p[:, 1] * jnp.sin(h)
    r = jnp.sqrt(a * a + b * b)
    phi = jnp.arctan2(b, a)
    dk = jnp.arccos(jnp.clip((c0 - target) / r, -1.0, 1.0))
    k0 = jnp.radians(knee0) * s  # pick the root nearer the genome's knee
    cand = jnp.stack([phi + dk, phi - dk])
    k = cand[jnp.argmin(jnp.abs(wrap_rad(cand - k0)), axis=0), jnp.arange(4)]
    return jnp.degrees(k0 + wrap_rad(k - k0)) * s



def wrap_rad(a):
    """Angle (radians) wrapped into [-pi, pi)."""
    return (a + jnp.pi) % (2 * jnp.pi) - jnp.pi
