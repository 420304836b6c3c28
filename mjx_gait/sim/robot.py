"""The robot spec: one object per robot that the rest of the simulation reads.

A robot is one folder, ``mjx_gait/robots/<name>/``: its MJCF (or, for the ERS-7, a pointer to
``assets/ers7.xml``, which pyproject ships as ``mjx_gait.assets``) and a ``robot.yaml`` that
maps the model onto what the crawl-gait CPG and the objectives need (docs/robots.md):

  - the four legs (LF, RF, LH, RH), each a hip-pitch and a knee joint, their actuators in
    control order and the sign that turns the CPG's angle (Sony's convention: fore hip
    positive swings the leg forward, hind hip positive swings it backward, knee positive
    flexes) into the model's joint angle;
  - the genome's box bounds and feasibility rule (the ERS-7's: the paper's eqs. 3-4; another
    robot's: its joint limits, read from the MJCF);
  - the servo model (Webots' rate-limited P control's constants), the standing pose and the
    settle (ramp, hold) before the gait, the paw geoms (spheres), the sensors the objectives
    read (IMU site, centre of mass, trunk pose, paw positions, touch), the fall rules, the
    default timestep and the body length (for speeds in body lengths per second).

``robot: <name>`` (a shipped folder) or ``robot: path/to/robot.yaml`` (a user's own) in a
config picks one (:func:`get`). A spec that does not match its model (a mapped joint, site,
geom or sensor the MJCF lacks) is refused in one line naming it (:class:`RobotError`).
"""

from __future__ import annotations

import dataclasses
import functools
import sys
from pathlib import Path

from mjx_gait.sim import robotyaml
from mjx_gait.sim.robotgenome import joint_ranges_deg  # noqa: F401  (re-exported)
from mjx_gait.sim.robotyaml import EXTRA_MODES  # noqa: F401  (re-exported)
# robot.yaml's reading (robotyaml), its genome (robotgenome), its model (robotmodel, robotmjcf)
from mjx_gait.sim.robotspec import (  # noqa: F401  (the spec's types, re-exported)
    GENES, GENOME_RULES, JOINT_SENSOR_KEYS, JOINTS, LEGS, SENSOR_KEYS, UNITS, FallRules,
    GenomeSpec, Robot, RobotError, SensesSpec, ServoSpec)

#: The shipped robots' folders (package data).
DIR = Path(__file__).resolve().parents[1] / "robots"
#: The paper's robot (Oliveira et al.'s Sony AIBO ERS-7): :func:`is_paper_robot`, and the
#: robot other robots' reference points are scaled from (`sim/reference.py`).
PAPER = "ers7"
#: The robot a config names when it names none (`Config.robot`, `PhysicsOptions.robot`): the
#: paper's. Nothing else defaults a robot.
DEFAULT = PAPER

# ---------------------------------------------------------------------------------------------
# Loading


def names() -> list[str]:
    """The shipped robots (folders of mjx_gait/robots with a robot.yaml), sorted."""
    return sorted(p.parent.name for p in DIR.glob("*/robot.yaml"))


def find(name_or_path: str | Path) -> Path:
    """The robot.yaml of a shipped robot's name, or a path: a yaml file, or a folder holding
    robot.yaml (which file is used is said once on stderr: "robot: using DIR/robot.yaml")."""
    text = str(name_or_path)
    shipped = DIR / text / "robot.yaml"
    if "/" not in text and not text.endswith((".yaml", ".yml")) and shipped.is_file():
        return shipped
    path = Path(text)
    if path.is_dir():
        if not (path / "robot.yaml").is_file():
            raise RobotError(f"robot: {text!r} is a directory without a robot.yaml")
        path = (path / "robot.yaml").resolve()
        _say_using(path)
    if not path.is_file():
        raise RobotError(f"robot: {text!r} is neither a shipped robot ({', '.join(names())}) "
                         f"nor a robot.yaml file")
    return path.resolve()


@functools.lru_cache(maxsize=None)
def _say_using(path: Path) -> None:
    """Once per process and file (the config is read again on resume, replay, report)."""
    print(f"robot: using {path}", file=sys.stderr)


def check_spec(name_or_path: str | Path) -> Path:
    """The robot.yaml of `name_or_path` (:func:`find`), its keys and values checked, its model
    not compiled (cheap: no MuJoCo; :func:`get` compiles and checks it).

    Raises:
      RobotError: one line naming the file and key (a malformed file: its line).
    """
    path = find(name_or_path)
    robotyaml.parse(path)
    return path


def files_digest(name_or_path: str | Path) -> str:
    """sha256 (hex) of a robot's robot.yaml and its MJCF, as bytes: what a run's resume checks
    is unchanged (a robot.yaml or model edited since would silently change the physics)."""
    import hashlib

    path = find(name_or_path)
    h = hashlib.sha256()
    for f in (path, robotyaml.parse(path)[0].xml_path):
        h.update(f.read_bytes())
    return h.hexdigest()


@functools.lru_cache(maxsize=32)
def _get(path: str, stamp=None) -> Robot:
    return from_yaml(Path(path))


def get(name_or_path: str | Path) -> Robot:
    """The :class:`Robot` of a shipped robot's name or a robot.yaml path; checked against its
    model (:func:`check_model`). Cached.

    Raises:
      RobotError: one line naming the file, key or missing model part.
    """
    path = find(name_or_path)
    st = path.stat()  # a robot.yaml rewritten in place is read again
    robot = _get(str(path), (st.st_mtime_ns, st.st_size))
    return robot


def is_paper_robot(robot: Robot) -> bool:
    """Whether `robot` is the paper's ERS-7 (its name and the shipped model file; a robot.yaml
    merely named "ers7" is not): the one robot set beside the paper's Table 1 and whose
    reference point is the paper's."""
    paper = get(PAPER)
    return (robot.name, robot.xml_path) == (paper.name, paper.xml_path)


def from_yaml(path: Path) -> Robot:
    """Reads and checks a robot.yaml (docs/robots.md), its MJCF path relative to the file, and
    checks the spec against its model (:func:`check_model`): what the model lacks (sensors,
    sites, a floor) is added, what robot.yaml leaves out is read from the model."""
    robot, genome = robotyaml.parse(path)
    from mjx_gait.sim import robotgenome, robotmodel

    robot = robotmodel.complete(robot, str(path))
    m = check_model(robot, str(path))
    space = robotgenome.genome_spec(f"{path}: genome", genome, robot, m)
    for i, g in enumerate(robot.loop_gaits):  # the box (the full rule: where the loop runs)
        for name, v, lo, hi in zip(GENES, g, space.lower, space.upper):
            if not lo <= v <= hi:
                raise RobotError(f"{path}: loop_gaits[{i}]: {name} {v:g} is outside the "
                                 f"genome's bounds [{lo:g}, {hi:g}]")
    return dataclasses.replace(robot, genome=space)


def check_model(robot: Robot, where: str = ""):
    """Compiles the robot's MJCF and checks every name the spec maps; returns the MjModel.

    Raises:
      RobotError: one line naming the first missing joint, actuator, geom, site, body or
        sensor (or a wrong actuator order, a paw that is not a sphere).
    """
    import mujoco

    from mjx_gait.sim import robotmjcf, robotmodel

    xml = robot.xml_path
    try:
        m = robotmjcf.spec(robot).compile()
    except ValueError as e:
        raise RobotError(f"{xml}: MuJoCo cannot load it: {str(e).splitlines()[0]}") from None
    obj = mujoco.mjtObj

    def find(kind, name, what):
        i = mujoco.mj_name2id(m, kind, name)
        if i < 0:
            raise RobotError(f"{xml}: the model has no {what} {name!r} (mapped in "
                             f"{where or robot.name})")
        return i

    for leg, pair in zip(LEGS, robot.joints):
        for j, name in zip(JOINTS, pair):
            jid = find(obj.mjOBJ_JOINT, name, f"{leg} {j} joint")
            if m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
                raise RobotError(f"{xml}: joint {name!r} ({leg} {j}) is not a hinge")
    want = robot.actuator_names
    for i, name in enumerate(want):
        aid = find(obj.mjOBJ_ACTUATOR, name, f"{LEGS[i // 2]} {JOINTS[i % 2]} actuator")
        jname = robot.joints[i // 2][i % 2]
        if mujoco.mj_id2name(m, obj.mjOBJ_JOINT, int(m.actuator_trnid[aid, 0])) != jname:
            raise RobotError(f"{xml}: actuator {name!r} does not drive joint {jname!r}")
    if m.nu != 8 or any(mujoco.mj_id2name(m, obj.mjOBJ_ACTUATOR, i) != n
                        for i, n in enumerate(want)):
        raise RobotError(f"{xml}: the model's actuators must be exactly {', '.join(want)}, in "
                         f"that order (control order LF, RF, LH, RH x hip, knee); it has "
                         f"{m.nu}")
    for leg, name in zip(LEGS, robot.paw_geoms):
        gid = find(obj.mjOBJ_GEOM, name, f"{leg} paw geom")
        if m.geom_type[gid] != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise RobotError(f"{xml}: paw geom {name!r} ({leg}) must be a sphere")
    for leg, name in zip(LEGS, robot.shin_bodies):
        find(obj.mjOBJ_BODY, name, f"{leg} shin body")
    find(obj.mjOBJ_SITE, robot.imu_site, "IMU site")
    find(obj.mjOBJ_BODY, robot.trunk_body, "trunk body")
    kinds = robotmodel.SENSOR_TYPES
    for field, names_ in robot.sensors.items():
        for name in names_:
            sid = find(obj.mjOBJ_SENSOR, name, f"{field} sensor")
            if m.sensor_type[sid] != kinds[field]:
                raise RobotError(f"{xml}: sensor {name!r} ({field}) must be a "
                                 f"{kinds[field].name[7:].lower()} sensor")
    return m
