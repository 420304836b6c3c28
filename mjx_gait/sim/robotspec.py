"""The robot spec's types (no MuJoCo, no JAX): the legs' and joints' names, the genome, servo
and fall-rule records, :class:`Robot` and :class:`RobotError`. :mod:`mjx_gait.sim.robot` reads
them from a robot.yaml and re-exports them; :mod:`mjx_gait.sim.robotmodel` applies them to
the MJCF."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

LEGS = ("LF", "RF", "LH", "RH")
"""Leg order everywhere (the CPG's leg axis)."""
JOINTS = ("hip", "knee")
"""Joint order of a leg (hip pitch, knee)."""
GENES = ("A_FL", "A_HL", "K_FL", "K_HL", "O_FL", "O_HL", "w_sw")
"""The CPG's genome (:mod:`mjx_gait.sim.genome`); the same layout on every robot."""
UNITS = ("deg", "deg", "deg", "deg", "deg", "deg", "rad/s")
GENOME_RULES = ("eq4", "joint_limits")
"""Feasibility rules: "eq4" (the paper's eq. 4 with the spec's constants) or "joint_limits"
(every hip and knee target inside the joint's range: O +- A/2 in the hip's, K .. K + A/2 in
the knee's)."""
SENSOR_KEYS = ("accelerometer", "com", "torso_pos", "torso_quat", "paw_pos", "touch", "imu_vel")
"""The sensor fields the objectives read (:data:`mjx_gait.sim.model.FIELD_SHAPES`)."""
JOINT_SENSOR_KEYS = ("joint_frc", "joint_vel")
"""Optional sensor fields: each a list of 8 sensor names in actuator order (actuatorfrc,
jointvel), the joint power of the cost of transport; without them it is NaN."""


class RobotError(ValueError):
    """A robot spec that cannot be used; str(e) is one line naming the key or the model part."""


@dataclasses.dataclass(frozen=True)
class GenomeSpec:
    """The genome's bounds and feasibility rule (units of :data:`UNITS`).

    Attributes:
      lower, upper: box bounds (7,) (paper eq. 3 and the derived K boxes for the ERS-7).
      rule: "eq4" or "joint_limits" (:data:`GENOME_RULES`).
      offset_bounds: ((lo, hi) fore, (lo, hi) hind): c_lo + A/2 <= O <= c_hi - A/2 (both rules;
        for "joint_limits" the hip joint's range in the CPG's signs).
      knee_bounds: eq4: -O + A/2 + c_lo <= K <= -O + A/2 + c_hi; joint_limits:
        c_lo <= K <= c_hi - A/2 (the knee joint's range: stance value plus the swing lift).
      shank: joint_limits only: None or ((s_lo, s_hi), ((a, b) fore, (a, b) hind)): the
        shank's pitch in stance, a (O +- A/2) + b K with a, b the model signs of the pair's
        hip and knee (both joints about the same axis), kept in [s_lo, s_hi] degrees: the foot
        stays below the knee (:func:`mjx_gait.sim.genome.knee_limits`).
    """

    lower: tuple
    upper: tuple
    rule: str = "eq4"
    offset_bounds: tuple = ((-40.0, 20.0), (-20.0, 40.0))
    knee_bounds: tuple = ((20.0, 50.0), (-5.0, 40.0))
    shank: tuple | None = None

    @property
    def lower_array(self) -> np.ndarray:
        return np.array(self.lower, dtype=np.float32)

    @property
    def upper_array(self) -> np.ndarray:
        return np.array(self.upper, dtype=np.float32)


@dataclasses.dataclass(frozen=True)
class ServoSpec:
    """Webots' position control of the leg motors (``physics.servo: webots``): each step the
    reference moves at v = clip(p (target - q), +-max_velocity), tracked by a stiff servo
    (track_kp N m/rad, track_kv N m s/rad) capped at max_torque (N m). Per joint kind
    (hip, knee) where a pair is given."""

    p: float  # 1/s
    max_velocity: tuple  # (hip, knee) rad/s
    max_torque: tuple  # (hip, knee) N m
    track_kp: float
    track_kv: float


@dataclasses.dataclass(frozen=True)
class FallRules:
    """When a gait has fallen (:func:`mjx_gait.sim.objectives.compute`); robot.yaml's `fall:`.

    Always: the trunk origin below `height_m` (m) or tilted beyond `tilt_deg` from upright at
    any sample. Lying down, where the spec asks for it (0 / None: off):
      - too few paws down: fewer than `min_paws_down` paws in contact in more than
        `few_paws_share` of the samples;
      - a body on the floor in more than `lying_share` of the samples: with `body_contact`,
        any collision geom of the robot but the paws in contact with the floor (a MuJoCo
        contact sensor per geom: exact, at the sample); or, from the samples' kinematics, a
        knee (its joint's centre, `knee_height_m` or lower) or the trunk (its collision geoms'
        lowest corner, `trunk_clearance_m` or lower).
    `trunk_corners` (8, 3) m: the corners of the trunk's collision geoms' box in its frame
    (filled in from the model)."""

    height_m: float
    tilt_deg: float
    min_paws_down: int = 0
    few_paws_share: float = 0.5
    knee_height_m: float = 0.0
    trunk_clearance_m: float | None = None
    lying_share: float = 0.2
    trunk_corners: tuple = ()
    body_contact: bool = False

    @property
    def lying(self) -> bool:
        """Whether a body on the floor counts (contact, knee or trunk rule on)."""
        return self.body_contact or self.knee_height_m > 0 or self.trunk_clearance_m is not None


@dataclasses.dataclass(frozen=True)
class SensesSpec:
    """The robot's real senses (robot.yaml's optional `senses:`), the closed loop's sensor model
    (`mjx_gait.loop.senses`, docs/closed-loop.md#real-senses): accelerometer and gyroscope
    white-noise densities ((m/s^2)/sqrt(Hz), (deg/s)/sqrt(Hz), per axis), a latency of
    0..2 samples, the probability per paw and sample that a contact reading is lost and how
    ("miss": read as no contact, "flip": inverted), and where the numbers come from."""

    acc_density: float = 0.0
    gyro_density: float = 0.0
    latency: int = 0
    dropout: float = 0.0
    dropout_mode: str = "miss"
    source: str = ""


@dataclasses.dataclass(frozen=True)
class Robot:
    """One robot: its model file and everything the simulation reads about it.

    Angles are degrees, lengths m, times s. Per-leg tuples are in :data:`LEGS` order, per-joint
    pairs (hip, knee).
    """

    name: str
    xml_path: Path
    joints: tuple  # ((hip, knee) joint names) x 4 legs
    actuators: tuple  # ((hip, knee) actuator names) x 4 legs: the model's actuators 0..7
    signs: tuple  # ((hip, knee) +-1) x 4: model angle = sign x CPG angle
    paw_geoms: tuple  # 4 sphere geom names
    shin_bodies: tuple  # 4 body names (where paw_shapes go)
    sensors: dict  # SENSOR_KEYS -> tuple of sensor names
    imu_site: str
    trunk_body: str
    stand_deg: tuple  # ((hip, knee) fore, (hip, knee) hind), CPG signs
    ramp_s: float
    hold_s: float
    fall: FallRules
    timestep_s: float | None  # the default physics step; None: the MJCF's
    body_length_m: float
    genome: GenomeSpec
    servo: ServoSpec
    contact_webots: tuple  # (soft_cfm, soft_erp, basic_timestep_s)
    paw_shapes: dict  # {"fore": shapes, "hind": shapes}: (type, size, pos, pitch)
    description: str = ""
    #: the robot's own Tchebycheff reference: ((objective name, value in its reported unit,
    #: e.g. ("velocity", 227.0) mm/s), ...) from robot.yaml's `reference:`; () : derived
    #: (docs/robots.md)
    reference: tuple = ()
    #: the model's actuated joints that the CPG does not drive (abduction, ...): ((joint
    #: name, pose rad), ...), held at their pose as `extra_mode` says (robotmodel.py)
    extra_joints: tuple = ()
    extra_mode: str = "hold"
    #: the keyframe the stand pose was read from (robot.yaml's `stand_keyframe`), or None
    stand_keyframe: str | None = None
    #: what robotmodel.py adds to the MJCF (floor, light, sites, sensors the model lacks):
    #: (kind, name, *args) rows, filled in when the spec is checked against its model
    generated: tuple = ()
    #: the model's leg actuators: "position" servos (used as they are) or torque "motor"s
    #: (robotmodel.py turns them into position servos with `servo`'s gains)
    servo_kind: str = "position"
    #: the distance (m) along x between the fore and the hind hip axes that levels the stand
    #: (robot.yaml's `hip_span_m`); None: measured on the model (`model.initial_qpos`)
    hip_span_m: float | None = None
    #: the sensor model of robot.yaml's `senses:` (noise, latency, dropouts), or None: the
    #: closed loop's ideal senses only
    senses: SensesSpec | None = None
    #: the closed-loop studies' default gaits (robot.yaml's `loop_gaits`: genomes, fastest
    #: first), or (): derived from the gene window (`loop/switching.default_gaits`)
    loop_gaits: tuple = ()

    def __hash__(self):
        return hash((self.name, str(self.xml_path)))

    # Derived ------------------------------------------------------------------------------
    @property
    def actuator_names(self) -> tuple:
        """Actuator names in control order: index = 2 * leg + joint."""
        return tuple(a for pair in self.actuators for a in pair)

    @property
    def sign_array(self) -> np.ndarray:
        """(8,) model sign per actuator, control order."""
        return np.array([s for pair in self.signs for s in pair], dtype=np.float64)

    @property
    def identity_signs(self) -> bool:
        return bool(np.all(self.sign_array == 1.0))

    def stand_pose_deg(self) -> np.ndarray:
        """(4, 2) degrees, CPG signs, (LF, RF, LH, RH) x (hip, knee)."""
        fore, hind = self.stand_deg
        return np.array([fore, fore, hind, hind], dtype=float)

    @property
    def webots_contact_solref(self) -> tuple:
        """Webots' default soft contact as MuJoCo's spring-damper: k = ERP / (CFM dt),
        c = (1 - ERP) / CFM, solref = (-k, -c)."""
        cfm, erp, dt = self.contact_webots
        return (-erp / (cfm * dt), -(1.0 - erp) / cfm)

    @property
    def fall_height_m(self) -> float:
        return self.fall.height_m

    @property
    def fall_tilt_deg(self) -> float:
        return self.fall.tilt_deg

    def body_lengths_per_s(self, velocity_mm_s):
        """A speed in mm/s as body lengths per second (`body_length_m`)."""
        return np.asarray(velocity_mm_s) * 1e-3 / self.body_length_m

    def max_velocity_array(self) -> np.ndarray:
        return np.tile(np.asarray(self.servo.max_velocity, float), 4)
