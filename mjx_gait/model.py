"""The ERS-7 model: the only module that knows `assets/ers7.xml`.

Everything else asks this module for the model, its actuator order, the layout of its sensor
data and the nominal standing pose. Sign convention (Sony's, see the XML header): fore J1
positive swings the leg forward, hind J1 positive swings it backward, J3 positive bends the
knee on both pairs. Angles here are degrees unless a name ends in `_rad`.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import mujoco
import numpy as np

XML_PATH = Path(__file__).resolve().parent.parent / "assets" / "ers7.xml"

LEGS = ("LF", "RF", "LH", "RH")
JOINTS = ("J1", "J3")  # hip pitch, knee
#: Actuator names in control order: index = 2 * leg + joint, matching cpg's (n, 4, 2) targets.
ACTUATORS = tuple(f"{leg}_{joint}" for leg in LEGS for joint in JOINTS)
PAW_GEOMS = tuple(f"{leg}_paw" for leg in LEGS)
PAW_RADIUS_M = 0.015

#: Nominal standing pose (degrees): hips straight, knees bent 30 deg (ers7-facts: ~0.143 m).
STAND_HIP_DEG = 0.0
STAND_KNEE_DEG = 30.0

#: Sensor names as in the XML, grouped into the sample fields the objectives use.
SENSOR_FIELDS = {
    "accelerometer": ("imu_acc",),  # (3,) m/s^2 in the torso (site) frame, gravity included
    "com": ("com",),  # (3,) m, whole-body centre of mass in the world frame
    "torso_pos": ("torso_pos",),  # (3,) m, torso frame origin (hip-axis height)
    "torso_quat": ("torso_quat",),  # (4,) w, x, y, z
    "paw_pos": tuple(f"{leg}_paw_pos" for leg in LEGS),  # (4, 3) m, paw sphere centres
    "touch": tuple(f"{leg}_touch" for leg in LEGS),  # (4,) N, normal force on each paw
}
FIELD_SHAPES = {
    "accelerometer": (3,),
    "com": (3,),
    "torso_pos": (3,),
    "torso_quat": (4,),
    "paw_pos": (4, 3),
    "touch": (4,),
}


@dataclasses.dataclass(frozen=True)
class PhysicsOptions:
    """Model options that the timestep study and the backends may override.

    Attributes:
      timestep_s: physics step (s); None keeps the XML's value.
      iterations: constraint-solver iterations; None keeps the XML's value.
      ls_iterations: line-search iterations; None keeps the XML's value.
    """

    timestep_s: float | None = None
    iterations: int | None = None
    ls_iterations: int | None = None


def load(options: PhysicsOptions = PhysicsOptions()) -> mujoco.MjModel:
    """Loads `assets/ers7.xml` with optional overrides.

    Raises:
      FileNotFoundError: if the XML is missing (message names the path).
    """
    if not XML_PATH.is_file():
        raise FileNotFoundError(f"{XML_PATH}: ERS-7 model file not found")
    return _load_cached(options)


@functools.lru_cache(maxsize=16)
def _load_cached(options: PhysicsOptions) -> mujoco.MjModel:
    m = mujoco.MjModel.from_xml_path(str(XML_PATH))
    if options.timestep_s is not None:
        m.opt.timestep = options.timestep_s
    if options.iterations is not None:
        m.opt.iterations = options.iterations
    if options.ls_iterations is not None:
        m.opt.ls_iterations = options.ls_iterations
    _check_layout(m)
    return m


def _check_layout(m: mujoco.MjModel) -> None:
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    if tuple(names) != ACTUATORS:
        raise ValueError(f"{XML_PATH}: actuators {names} are not in the order {ACTUATORS}")


def sensor_slices(m: mujoco.MjModel) -> dict[str, tuple[int, int]]:
    """(start, stop) into `sensordata` for each field of SENSOR_FIELDS (contiguous in the XML)."""
    out = {}
    for field, names in SENSOR_FIELDS.items():
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in names]
        if min(ids) < 0:
            raise ValueError(f"{XML_PATH}: missing sensor(s) for {field}: {names}")
        start = int(m.sensor_adr[ids[0]])
        stop = int(m.sensor_adr[ids[-1]] + m.sensor_dim[ids[-1]])
        if stop - start != int(np.prod(FIELD_SHAPES[field])):
            raise ValueError(f"{XML_PATH}: sensors of {field} are not contiguous")
        out[field] = (start, stop)
    return out


def split_sensordata(sensordata, slices: dict[str, tuple[int, int]]) -> dict:
    """Splits (..., nsensordata) arrays into the named fields of FIELD_SHAPES (numpy or jax)."""
    lead = sensordata.shape[:-1]
    return {
        k: sensordata[..., a:b].reshape(lead + FIELD_SHAPES[k]) for k, (a, b) in slices.items()
    }


def actuator_limits_rad(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Control range of the 8 servos (radians), in ACTUATORS order."""
    return m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()


def joint_qpos_adr(m: mujoco.MjModel) -> np.ndarray:
    """qpos address of each actuated joint, in ACTUATORS order."""
    return np.array([m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)])


def stand_pose_deg() -> np.ndarray:
    """The nominal standing pose, (4, 2) degrees in (LF, RF, LH, RH) x (hip, knee)."""
    return np.tile(np.array([STAND_HIP_DEG, STAND_KNEE_DEG]), (4, 1))


def initial_qpos(m: mujoco.MjModel, pose_deg: np.ndarray | None = None) -> np.ndarray:
    """A qpos with the robot in `pose_deg` (default: nominal stand), torso level, paws on the floor.

    The torso is lowered so that the lowest paw just touches the floor (0.5 mm above it, so the
    first step starts without penetration) and pitched so that fore and hind paws are level.
    """
    pose = stand_pose_deg() if pose_deg is None else np.asarray(pose_deg, dtype=float)
    d = mujoco.MjData(m)
    qpos = m.qpos0.copy()
    qpos[joint_qpos_adr(m)] = np.deg2rad(pose.reshape(-1))
    paws = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in PAW_GEOMS]

    def paw_z(pitch_rad: float, height: float) -> np.ndarray:
        qpos[2] = height
        qpos[3:7] = [np.cos(pitch_rad / 2), 0.0, np.sin(pitch_rad / 2), 0.0]
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        return d.geom_xpos[paws, 2] - PAW_RADIUS_M

    # Pitch (about +y: positive lowers the nose) so fore and hind paws are level.
    pitch = 0.0
    for _ in range(4):
        z = paw_z(pitch, 0.3)
        gap = z[:2].mean() - z[2:].mean()  # fore minus hind (m); hips are 0.13 m apart
        pitch += np.arcsin(np.clip(gap / 0.13, -0.5, 0.5))
    z = paw_z(pitch, 0.3)
    paw_z(pitch, 0.3 - z.min() + 5e-4)
    return qpos.copy()


def nominal_torso_height(m: mujoco.MjModel) -> float:
    """Torso-origin height (m) of the nominal standing pose with the paws on the floor."""
    return float(initial_qpos(m)[2])
