"""The robot model: loads a robot's MJCF (its spec, :mod:`mjx_gait.sim.robot`) with the run's
physics variants, and answers for its actuator order, sensor layout and standing pose.

Everything else asks this module for the model; which robot is `PhysicsOptions.robot` (the
default ``ers7``: `assets/ers7.xml`, through `mjx_gait/robots/ers7/robot.yaml`). Sign
convention of the CPG's angles (Sony's, see the ERS-7 XML header): fore hip positive swings the
leg forward, hind hip positive swings it backward, knee positive bends the knee on both pairs;
a robot's spec maps them onto its joints (`Robot.signs`). Angles here are degrees unless a name
ends in `_rad`.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from mjx_gait.sim import robot as robot_lib
from mjx_gait.sim import robotmjcf
from mjx_gait.sim.options import (  # noqa: F401
    CONTACTS, PAWS, SAMPLE_S, SERVOS, PhysicsOptions, is_webots)


LEGS = robot_lib.LEGS

#: The sample fields the objectives use (a robot's `Robot.sensors` names the sensors of each):
# accelerometer (3,) m/s^2 in the torso (site) frame, gravity included; com (3,) m, whole-body
# centre of mass in the world frame; torso_pos (3,) m, torso frame origin (hip-axis height);
# torso_quat (4,) w, x, y, z; paw_pos (4, 3) m, paw sphere centres; touch (4,) N, normal force
# on each paw; imu_vel (3,) m/s, the accelerometer point's velocity, world frame.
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
    "knee_pos": (4, 3),
    "body_contact": None,  # (n,): one per collision geom of the robot but the paws
    "probe": (1,),
}


def robot_of(options: PhysicsOptions) -> robot_lib.Robot:
    """The :class:`mjx_gait.sim.robot.Robot` spec of `options` (its `robot`)."""
    return robot_lib.get(options.robot)


def load(options: PhysicsOptions) -> mujoco.MjModel:
    """Loads the robot's MJCF (`options.robot`'s) with the options' overrides.

    Raises:
      FileNotFoundError: if the XML is missing (message names the path).
    """
    xml = robot_of(options).xml_path
    if not xml.is_file():
        raise FileNotFoundError(f"{xml}: robot model file not found")
    return _load_cached(options)


def _variant_spec(options: PhysicsOptions) -> mujoco.MjSpec:
    """The XML as an MjSpec with the options' paw, servo and contact variants applied (none
    for sphere / position / mujoco: the XML as written)."""
    robot = robot_of(options)
    spec = robotmjcf.spec(robot)  # robot.yaml's mapping applied (the ERS-7's: as written)
    if is_webots(options.paw) and any(robot.paw_shapes.values()):
        _webots_paws(spec, robot)
    if is_webots(options.servo):
        sv = robot.servo
        for i, name in enumerate(robot.actuator_names):
            a = spec.actuator(name)
            a.gainprm[0] = sv.track_kp
            a.biasprm[1], a.biasprm[2] = -sv.track_kp, -sv.track_kv
            torque = sv.max_torque[i % 2]
            a.forcerange = [-torque, torque]
    if is_webots(options.contact):
        for g in spec.geoms:
            if g.conaffinity or g.contype:
                g.solref = list(robot.webots_contact_solref)
    if options.rough_floor_mm > 0:
        _rough_floor(spec, options.rough_floor_mm * 1e-3, options.floor_sides_m)
    if options.probe:
        _chest_probe(spec, robot)
    return spec


#: The chest distance probe (`PhysicsOptions.probe`): its site and sensor name, where it sits
#: below the trunk's front (m) and how far below the trunk's forward axis it looks (degrees).
PROBE_NAME = "chest_probe"
PROBE_DROP_M = 0.03
PROBE_PITCH_DEG = 45.0


def _chest_probe(spec: mujoco.MjSpec, robot: robot_lib.Robot) -> None:
    """A rangefinder on a site at the trunk's front, its z axis (the ray) PROBE_PITCH_DEG
    below the trunk's +x: the site frame is rotated about y by 90 + PROBE_PITCH_DEG degrees."""
    trunk = spec.body(robot.trunk_body)
    site = trunk.add_site()
    site.name = PROBE_NAME
    site.pos = [robot.body_length_m / 2, 0.0, -PROBE_DROP_M]
    half = np.radians(90.0 + PROBE_PITCH_DEG) / 2
    site.quat = [np.cos(half), 0.0, np.sin(half), 0.0]
    site.size = [0.004, 0.004, 0.004]
    spec.add_sensor(name=PROBE_NAME, type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=PROBE_NAME,
                    intprm=[1, 0, 0])  # data="dist" (the distance only)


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
#: The flat shoulders beside the height field (`PhysicsOptions.floor_sides_m`): -y side, +y side.
TERRAIN_SIDE_NAMES = ("terrain_side_right", "terrain_side_left")


def _rough_floor(spec: mujoco.MjSpec, height_m: float, sides_m: float = 0.0) -> None:
    """Adds the height field of a rough floor of height `height_m` (m) and lowers the plane;
    with `sides_m` > 0 also a flat shoulder that wide on each side of it (y beyond TERRAIN_Y),
    its top at z = 0, colliding and rubbing as the height field does.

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
    for name, sign in zip(TERRAIN_SIDE_NAMES, (-1.0, 1.0)) if sides_m > 0 else ():
        b = spec.worldbody.add_geom()
        b.name, b.type = name, mujoco.mjtGeom.mjGEOM_BOX
        b.size = [(TERRAIN_X[1] - TERRAIN_X[0]) / 2, sides_m / 2, height_m / 2]
        edge = TERRAIN_Y[1] if sign > 0 else TERRAIN_Y[0]
        b.pos = [(TERRAIN_X[0] + TERRAIN_X[1]) / 2, edge + sign * sides_m / 2, -height_m / 2]
        b.contype, b.conaffinity, b.condim = g.contype, g.conaffinity, g.condim
        b.friction, b.solref, b.solimp = g.friction, g.solref, g.solimp
        b.material = g.material
    floor.pos = [floor.pos[0], floor.pos[1], -height_m]


def paw_shape_name(leg: str, kind: str) -> str:
    """The name of a paw shape `_webots_paws` adds (one per kind and leg)."""
    return f"{leg}_paw_{kind}"


def paw_shape_names(robot: robot_lib.Robot) -> set:
    """The names of every paw shape of the robot (`paw_shapes`, `physics.paw: webots`)."""
    return {paw_shape_name(leg, kind) for i, leg in enumerate(LEGS)
            for kind, *_ in robot.paw_shapes.get("fore" if i < 2 else "hind", ())}


def _webots_paws(spec: mujoco.MjSpec, robot: robot_lib.Robot) -> None:
    """Adds the robot's `paw_shapes` (the ERS-7's: the Webots proto's shin/paw collision
    shapes) beside each paw sphere.

    The XML's paw sphere (r 0.015 at the paw) is the proto's TouchSensor, a solid that collides
    like the others and reaches 1-4 mm lower than the proto's r 0.017 paw sphere, so it stays:
    it carries the robot on flat ground, the added shapes touch only when the shin tilts."""
    types = {"sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "box": mujoco.mjtGeom.mjGEOM_BOX,
             "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    for i, leg in enumerate(LEGS):
        paw = spec.geom(robot.paw_geoms[i])
        shin = spec.body(robot.shin_bodies[i])
        for kind, size, pos, pitch in robot.paw_shapes["fore" if i < 2 else "hind"]:
            g = shin.add_geom()
            g.name = paw_shape_name(leg, kind)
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
    robot = robot_of(options)
    if options.timestep_s is not None:
        m.opt.timestep = options.timestep_s
    elif robot.timestep_s is not None and robot.timestep_s != m.opt.timestep:
        m.opt.timestep = robot.timestep_s  # the spec's default step over the MJCF's
    if options.iterations is not None:
        m.opt.iterations = options.iterations
    if options.ls_iterations is not None:
        m.opt.ls_iterations = options.ls_iterations
    _check_layout(m, robot_of(options))
    return m


def total_mass_kg(options: PhysicsOptions) -> float:
    """The robot's mass (kg, every body) of the model `options` load: the cost of
    transport's weight."""
    return float(load(options).body_subtreemass[0])


def _check_layout(m: mujoco.MjModel, robot: robot_lib.Robot) -> None:
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu))
    if names != robot.actuator_names:
        raise ValueError(f"{robot.xml_path}: actuators {list(names)} are not in the order "
                         f"{robot.actuator_names}")


def sensor_slices(m: mujoco.MjModel, robot: robot_lib.Robot) -> dict:
    """Where each field of the robot's sensors lies in `sensordata`: (start, stop) where the
    field's sensors are contiguous (the ERS-7's XML lists them so), else an index array."""
    out = {}
    for field, names in robot.sensors.items():
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in names]
        if min(ids) < 0:
            raise ValueError(f"{robot.xml_path}: missing sensor(s) for {field}: {names}")
        start = int(m.sensor_adr[ids[0]])
        stop = int(m.sensor_adr[ids[-1]] + m.sensor_dim[ids[-1]])
        idx = np.concatenate([np.arange(m.sensor_adr[i], m.sensor_adr[i] + m.sensor_dim[i])
                              for i in ids])
        if FIELD_SHAPES[field] is not None and idx.size != int(np.prod(FIELD_SHAPES[field])):
            raise ValueError(f"{robot.xml_path}: sensors of {field} have {idx.size} values, "
                             f"not {int(np.prod(FIELD_SHAPES[field]))}")
        contiguous = stop - start == idx.size and np.array_equal(idx, np.arange(start, stop))
        out[field] = (start, stop) if contiguous else tuple(int(i) for i in idx)
    probe = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, PROBE_NAME)
    if probe >= 0:  # `PhysicsOptions.probe`
        out["probe"] = (int(m.sensor_adr[probe]), int(m.sensor_adr[probe]) + 1)
    return out


def split_sensordata(sensordata, slices: dict) -> dict:
    """Splits (..., nsensordata) arrays into the named fields of FIELD_SHAPES (numpy or jax)."""
    lead = sensordata.shape[:-1]
    out = {}
    for k, where in slices.items():
        shape = FIELD_SHAPES[k]
        if len(where) == 2 and (shape is None or int(np.prod(shape)) != 2):
            part = sensordata[..., where[0]:where[1]]
        else:
            part = sensordata[..., np.asarray(where)]
        out[k] = part.reshape(lead + (shape if shape is not None else (-1,)))
    return out


def joint_qpos_adr(m: mujoco.MjModel) -> np.ndarray:
    """qpos address of each actuated joint, in actuator (control) order."""
    return np.array([m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)])


def stand_pose_deg(robot: robot_lib.Robot) -> np.ndarray:
    """The nominal standing pose, (4, 2) degrees in (LF, RF, LH, RH) x (hip, knee), in the
    CPG's signs (the ERS-7's: hips straight, knees bent 30 deg, ~0.143 m hip height)."""
    return robot.stand_pose_deg()


def to_joint_rad(deg, robot: robot_lib.Robot):
    """CPG angles (degrees, (..., 8) control order) -> the model's joint angles (rad)."""
    rad = np.radians(np.asarray(deg, dtype=float))
    return rad if robot.identity_signs else rad * robot.sign_array


def initial_qpos(m: mujoco.MjModel, robot: robot_lib.Robot,
                 pose_deg: np.ndarray | None = None) -> np.ndarray:
    """A qpos with the robot in `pose_deg` (default: nominal stand), torso level, paws on the floor.

    The torso is lowered so that the lowest paw just touches the floor (0.5 mm above it, so the
    first step starts without penetration) and pitched so that fore and hind paws are level.
    """
    pose = stand_pose_deg(robot) if pose_deg is None else np.asarray(pose_deg, dtype=float)
    d = mujoco.MjData(m)
    qpos = m.qpos0.copy()
    qpos[joint_qpos_adr(m)] = (np.deg2rad(pose.reshape(-1)) if robot.identity_signs
                               else to_joint_rad(pose.reshape(-1), robot))
    for name, angle in robot.extra_joints:  # held (or locked) at their pose
        qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = angle
    paws = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in robot.paw_geoms]
    # fore and hind hip axes: robot.yaml's `hip_span_m` (the ERS-7's 0.13 m), else the model's
    span = robot.hip_span_m if robot.hip_span_m is not None else _hip_span(m, robot)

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
        gap = z[:2].mean() - z[2:].mean()  # fore minus hind (m)
        pitch += np.arcsin(np.clip(gap / span, -0.5, 0.5))
    z = paw_z(pitch, 0.3)
    paw_z(pitch, 0.3 - z.min() + 5e-4)
    return qpos.copy()


def _hip_span(m: mujoco.MjModel, robot: robot_lib.Robot) -> float:
    """Distance (m) along x between the fore and the hind hip axes (model frame at qpos0)."""
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    x = [d.xanchor[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot.joints[i][0]), 0]
         for i in range(4)]
    return float(max(abs(np.mean(x[:2]) - np.mean(x[2:])), 1e-3))


def initial_data(m: mujoco.MjModel, robot: robot_lib.Robot) -> mujoco.MjData:
    """The state every evaluation starts from: nominal stand (:func:`initial_qpos`), servo
    targets at the stand pose, forward dynamics done."""
    d = mujoco.MjData(m)
    d.qpos[:] = initial_qpos(m, robot)
    d.ctrl[:] = (np.radians(stand_pose_deg(robot).reshape(-1)) if robot.identity_signs
                 else to_joint_rad(stand_pose_deg(robot).reshape(-1), robot))
    mujoco.mj_forward(m, d)
    return d


def nominal_torso_height(m: mujoco.MjModel, robot: robot_lib.Robot) -> float:
    """Torso-origin height (m) of the nominal standing pose with the paws on the floor."""
    return float(initial_qpos(m, robot)[2])
