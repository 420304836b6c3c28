"""The ERS-7 model: the only module that knows `assets/ers7.xml`.

Everything else asks this module for the model, its actuator order, the layout of its sensor
data and the nominal standing pose. Sign convention (Sony's, see the XML header): fore J1
positive swings the leg forward, hind J1 positive swings it backward, J3 positive bends the
knee on both pairs. Angles here are degrees unless a name ends in `_rad`.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
from pathlib import Path

import mujoco
import numpy as np


def _xml_path() -> Path:
    """`assets/ers7.xml`, shipped in the package as `mjx_gait.assets` (pyproject maps the
    top-level folder there); a source checkout on `PYTHONPATH` without an install reads it
    from the folder beside the package."""
    try:
        res = importlib.resources.files("mjx_gait.assets") / "ers7.xml"
        if res.is_file():
            return Path(str(res))
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "assets" / "ers7.xml"


XML_PATH = _xml_path()

#: The sensor sample period (s): the paper's 30 ms "sensorial cycle" (`physics.Timing.sample_s`).
SAMPLE_S = 0.03

LEGS = ("LF", "RF", "LH", "RH")
JOINTS = ("J1", "J3")  # hip pitch, knee
#: Actuator names in control order: index = 2 * leg + joint, matching cpg's (n, 4, 2) targets.
ACTUATORS = tuple(f"{leg}_{joint}" for leg in LEGS for joint in JOINTS)
PAW_GEOMS = tuple(f"{leg}_paw" for leg in LEGS)

#: Nominal standing pose (degrees): hips straight, knees bent 30 deg (docs/design.md#the-robot-model: ~0.143 m).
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
    "imu_vel": ("imu_vel",),  # (3,) m/s, the accelerometer point's velocity, world frame
    "joint_frc": tuple(f"{a}_frc" for a in ACTUATORS),  # (8,) N m, actuator force, gear 1
    "joint_vel": tuple(f"{a}_vel" for a in ACTUATORS),  # (8,) rad/s, joint velocity
}
FIELD_SHAPES = {
    "accelerometer": (3,),
    "com": (3,),
    "torso_pos": (3,),
    "torso_quat": (4,),
    "paw_pos": (4, 3),
    "touch": (4,),
    "imu_vel": (3,),
    "joint_frc": (8,),
    "joint_vel": (8,),
}


PAWS = ("sphere", "webots")
SERVOS = ("position", "webots")
CONTACTS = ("mujoco", "webots")

#: Webots' position control of the ERS-7 leg motors (AiboErs7.proto, WbMotor): each step the
#: motor is driven at v = P (target - q), clipped to maxVelocity, by a joint motor with force
#: limit maxTorque. P is Webots' default controlPID (the proto sets none).
WEBOTS_SERVO_P = 10.0  # 1/s
WEBOTS_MAX_VELOCITY = {"J1": 2.8143, "J3": 2.8361}  # rad/s
WEBOTS_MAX_TORQUE = 5.4542  # N m
#: The stiff tracker that stands in for ODE's velocity motor (which meets v exactly while the
#: torque stays under the cap): a position servo on the rate-limited reference.
WEBOTS_TRACK_KP = 100.0  # N m / rad
WEBOTS_TRACK_KV = 2.0  # N m s / rad
#: Webots' default contact (ContactProperties softCFM 0.001, softERP 0.2) at the default
#: basicTimeStep of 32 ms, as the spring-damper ODE makes of it: k = ERP / (CFM dt),
#: c = (1 - ERP) / CFM; MuJoCo takes it directly as solref = (-k, -c).
WEBOTS_CONTACT_SOLREF = (-0.2 / (1e-3 * 0.032), -0.8 / 1e-3)  # (-6250 N/m, -800 N s/m)


@dataclasses.dataclass(frozen=True)
class PhysicsOptions:
    """Model options that the timestep study, the backends and the fidelity study override.

    The defaults are the paper-faithful robot (docs/fidelity.md): the Webots proto's paw and
    shin collision shapes and its rate-limited servos on the XML's model.

    Attributes:
      timestep_s: physics step (s); None keeps the XML's value.
      iterations: constraint-solver iterations; None keeps the XML's value.
      ls_iterations: line-search iterations; None keeps the XML's value.
      paw: "sphere" (the XML's r 0.015 sphere, which is the Webots proto's paw TouchSensor) or
        "webots" (plus the proto's other shin bounding objects: an r 0.017 sphere, the fore
        claws and the lower-shin boxes, which touch the floor only when the shin tilts).
      servo: "position" (the XML's kp 8 N m/rad, kv 0.15, +-3 N m servos) or "webots" (Webots'
        rate-limited P control: `physics.controls` turns each target into the reference
        q' = clip(P (target - q), +-maxVelocity), tracked by a stiff servo capped at maxTorque).
      contact: "mujoco" (the XML's default solref/solimp) or "webots" (Webots' default soft
        contact as a spring-damper, WEBOTS_CONTACT_SOLREF).
      rough_floor_mm: 0 (the XML's flat plane) or the height h (mm) of a rough floor: a height
        field `TERRAIN_NAME` over the walking area whose surface lies between z = -h and 0, the
        plane lowered to z = -h under it. Its heights are flat (z = 0) until a world sets
        them (`mjx_gait.sim.worlds`); the rolled-out worlds always set them.
      contact_buffer: MuJoCo Warp only: its contact and constraint buffers as a multiple of
        the most one world can need (`physics.contact_capacity`); below 1 an overflow is
        possible and stops the run. The model itself is unchanged.
      warp_graph: MuJoCo Warp only: CUDA graph capture of MJX's Warp calls, "jax", "warp" or
        "none" (None: MJX's default, "warp" on a GPU). The model itself is unchanged.
    """

    timestep_s: float | None = None
    iterations: int | None = None
    ls_iterations: int | None = None
    paw: str = "webots"
    servo: str = "webots"
    contact: str = "mujoco"
    rough_floor_mm: float = 0.0
    contact_buffer: float = 1.0
    warp_graph: str | None = None

    def __post_init__(self):
        for name, allowed in (("paw", PAWS), ("servo", SERVOS), ("contact", CONTACTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}: must be one of {allowed}, got {getattr(self, name)!r}")
        if not self.rough_floor_mm >= 0:
            raise ValueError(f"rough_floor_mm: must be >= 0, got {self.rough_floor_mm!r}")
        if not self.contact_buffer > 0:
            raise ValueError(f"contact_buffer: must be > 0, got {self.contact_buffer!r}")
        if self.warp_graph not in (None, "jax", "warp", "none"):
            raise ValueError(f"warp_graph: must be one of jax, warp, none, got "
                             f"{self.warp_graph!r}")


def load(options: PhysicsOptions = PhysicsOptions()) -> mujoco.MjModel:
    """Loads `assets/ers7.xml` with optional overrides.

    Raises:
      FileNotFoundError: if the XML is missing (message names the path).
    """
    if not XML_PATH.is_file():
        raise FileNotFoundError(f"{XML_PATH}: ERS-7 model file not found")
    return _load_cached(options)


def _variant_spec(options: PhysicsOptions) -> mujoco.MjSpec:
    """The XML as an MjSpec with the options' paw, servo and contact variants applied (none
    for sphere / position / mujoco: the XML as written)."""
    spec = mujoco.MjSpec.from_file(str(XML_PATH))
    if options.paw == "webots":
        _webots_paws(spec)
    if options.servo == "webots":
        for name in ACTUATORS:
            a = spec.actuator(name)
            a.gainprm[0] = WEBOTS_TRACK_KP
            a.biasprm[1], a.biasprm[2] = -WEBOTS_TRACK_KP, -WEBOTS_TRACK_KV
            a.forcerange = [-WEBOTS_MAX_TORQUE, WEBOTS_MAX_TORQUE]
    if options.contact == "webots":
        for g in spec.geoms:
            if g.conaffinity or g.contype:
                g.solref = list(WEBOTS_CONTACT_SOLREF)
    if options.rough_floor_mm > 0:
        _rough_floor(spec, options.rough_floor_mm * 1e-3)
    return spec


#: The rough floor's height field (`PhysicsOptions.rough_floor_mm`): TERRAIN_NCOL x TERRAIN_NROW
#: nodes 2 cm apart over x in TERRAIN_X, y in TERRAIN_Y (m). The robot starts at the origin
#: facing +x; 12 s at the fastest gaits (~150 mm/s) is 1.8 m, so the patch covers every gait
#: seen so far (a gait that leaves it walks on the plane z = -h beyond).
TERRAIN_NAME = "terrain"
TERRAIN_X = (-0.5, 2.5)
TERRAIN_Y = (-0.5, 0.5)
TERRAIN_CELL_M = 0.02
TERRAIN_NCOL = round((TERRAIN_X[1] - TERRAIN_X[0]) / TERRAIN_CELL_M) + 1
TERRAIN_NROW = round((TERRAIN_Y[1] - TERRAIN_Y[0]) / TERRAIN_CELL_M) + 1


def _rough_floor(spec: mujoco.MjSpec, height_m: float) -> None:
    """Adds the height field of a rough floor of height `height_m` (m) and lowers the plane.

    The height field collides on its own contype bit (2) with every robot collision geom but
    the cylinders (the Webots fore claws): MJX has no height-field/cylinder collision, so in
    both backends the claws meet only the plane beneath (z = -h), which keeps C and MJX alike.
    """
    floor = spec.geom("floor")
    for geom in spec.geoms:
        if geom.conaffinity & 1 and geom.type != mujoco.mjtGeom.mjGEOM_CYLINDER:
            geom.conaffinity |= 2
    hf = spec.add_hfield()
    hf.name = TERRAIN_NAME
    hf.nrow, hf.ncol = TERRAIN_NROW, TERRAIN_NCOL
    hf.size = [(TERRAIN_X[1] - TERRAIN_X[0]) / 2, (TERRAIN_Y[1] - TERRAIN_Y[0]) / 2,
               height_m, 0.01]
    hf.userdata = [1.0] * (TERRAIN_NROW * TERRAIN_NCOL)  # flat at z = 0 until a world sets it
    g = spec.worldbody.add_geom()
    g.name = TERRAIN_NAME
    g.type = mujoco.mjtGeom.mjGEOM_HFIELD
    g.hfieldname = TERRAIN_NAME
    g.pos = [(TERRAIN_X[0] + TERRAIN_X[1]) / 2, (TERRAIN_Y[0] + TERRAIN_Y[1]) / 2, -height_m]
    g.contype, g.conaffinity, g.condim = 2, 0, floor.condim
    g.friction, g.solref, g.solimp = floor.friction, floor.solref, floor.solimp
    g.material = floor.material
    floor.pos = [floor.pos[0], floor.pos[1], -height_m]


#: The Webots proto's shin bounding objects (AiboErs7.proto), in the shin frame of this model
#: (origin at the knee axis, x forward, z up at J3 = 0; the proto's own shin frame is the same
#: one with its axes permuted): (type, size, pos, pitch about y in rad). The boxes are the lower
#: shin, not flat feet: their lowest corner stays 0.8-1.2 cm above the sphere's bottom with
#: the shin upright, so the sphere carries the robot and a box touches only at large tilts.
WEBOTS_SHIN = {
    "fore": (("sphere", (0.017,), (-0.0019, 0.0, -0.0600), 0.0),
             ("cylinder", (0.009, 0.0075), (0.0090, 0.0, -0.0660), None),  # claws, axis y
             ("box", (0.0175, 0.0185, 0.023), (-0.0040, 0.0, -0.0400), -0.2264)),
    "hind": (("sphere", (0.017,), (0.012972, 0.0, -0.06453), 0.0),
             ("box", (0.0175, 0.0185, 0.040), (0.0045885, 0.0, -0.0290), -0.057204)),
}


def _webots_paws(spec: mujoco.MjSpec) -> None:
    """Adds the Webots proto's shin/paw collision shapes beside each paw sphere.

    The XML's paw sphere (r 0.015 at the paw) is the proto's TouchSensor, a solid that collides
    like the others and reaches 1-4 mm lower than the proto's r 0.017 paw sphere, so it stays:
    it carries the robot on flat ground, the added shapes touch only when the shin tilts."""
    types = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "box": mujoco.mjtGeom.mjGEOM_BOX,
             "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    for leg in LEGS:
        paw = spec.geom(f"{leg}_paw")
        shin = spec.body(f"{leg}_shin")
        for kind, size, pos, pitch in WEBOTS_SHIN["fore" if "F" in leg else "hind"]:
            g = shin.add_geom()
            g.name = f"{leg}_paw_{kind}"
            g.contype, g.conaffinity, g.group = paw.contype, paw.conaffinity, paw.group
            g.density, g.condim, g.friction = 0.0, paw.condim, paw.friction
            g.rgba = paw.rgba
            g.type = types[kind]
            g.size = list(size) + [0.0] * (3 - len(size))
            g.pos = list(pos)
            if pitch is None:  # cylinder axis along the shin's y
                g.quat = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
            else:
                g.quat = [np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0]


@functools.lru_cache(maxsize=16)
def _load_cached(options: PhysicsOptions) -> mujoco.MjModel:
    m = _variant_spec(options).compile()
    if options.timestep_s is not None:
        m.opt.timestep = options.timestep_s
    if options.iterations is not None:
        m.opt.iterations = options.iterations
    if options.ls_iterations is not None:
        m.opt.ls_iterations = options.ls_iterations
    _check_layout(m)
    return m


def total_mass_kg(options: PhysicsOptions = PhysicsOptions()) -> float:
    """The robot's mass (kg, every body) of the model `options` load: the cost of
    transport's weight."""
    return float(load(options).body_subtreemass[0])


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
        return d.geom_xpos[paws, 2] - m.geom_size[paws, 0]  # the paw spheres' bottoms

    # Pitch (about +y: positive lowers the nose) so fore and hind paws are level.
    pitch = 0.0
    for _ in range(4):
        z = paw_z(pitch, 0.3)
        gap = z[:2].mean() - z[2:].mean()  # fore minus hind (m); hips are 0.13 m apart
        pitch += np.arcsin(np.clip(gap / 0.13, -0.5, 0.5))
    z = paw_z(pitch, 0.3)
    paw_z(pitch, 0.3 - z.min() + 5e-4)
    return qpos.copy()


def initial_data(m: mujoco.MjModel) -> mujoco.MjData:
    """The state every evaluation starts from: nominal stand (:func:`initial_qpos`), servo
    targets at the stand pose, forward dynamics done."""
    d = mujoco.MjData(m)
    d.qpos[:] = initial_qpos(m)
    d.ctrl[:] = np.radians(stand_pose_deg().reshape(-1))
    mujoco.mj_forward(m, d)
    return d


def nominal_torso_height(m: mujoco.MjModel) -> float:
    """Torso-origin height (m) of the nominal standing pose with the paws on the floor."""
    return float(initial_qpos(m)[2])
