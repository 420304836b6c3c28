"""The simulation's option records and names, importable without JAX or MuJoCo: what the
config validates before the command line loads the physics (``mjx_gait.config``,
``mjx_gait.sim.settings``).

- :class:`PhysicsOptions` and the robot variants (:mod:`mjx_gait.sim.model`, which compiles
  the model from them), the sensor sample period;
- :class:`WorldSpec`, the randomised worlds' settings (:mod:`mjx_gait.sim.worlds` draws them);
- :class:`MeasureOptions` and the objectives' registry (:mod:`mjx_gait.sim.objectives`
  computes them);
- the CPG's knee rules (:mod:`mjx_gait.sim.cpg`).

Each of those modules re-exports its names (``model.PhysicsOptions``, ``objectives.REGISTRY``,
...), which is how the rest of the package reads them.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from mjx_gait.sim import robot as robot_lib

#: The sensor sample period (s): the paper's 30 ms "sensorial cycle" (`physics.Timing.sample_s`).
SAMPLE_S = 0.03
#: The paper's simulator's variant of each choice that has one (`physics.paw`, `servo`,
#: `contact`, `measure.accelerometer`; docs/fidelity.md): :func:`is_webots` asks for it.
WEBOTS = "webots"
PAWS = ("sphere", WEBOTS)
SERVOS = ("position", WEBOTS)
CONTACTS = ("mujoco", WEBOTS)


def is_webots(choice: str) -> bool:
    """Whether a paw, servo, contact or accelerometer choice is the Webots (paper) variant."""
    return choice == WEBOTS


@dataclasses.dataclass(frozen=True)
class PhysicsOptions:
    """Model options that the timestep study, the backends and the fidelity study override.

    The defaults are the paper-faithful robot (docs/fidelity.md): the Webots proto's paw and
    shin collision shapes and its rate-limited servos on the XML's model.

    Attributes:
      robot: a shipped robot's name (``mjx_gait/robots/<name>/``) or the absolute path of a
        robot.yaml (:func:`mjx_gait.sim.robot.get`); default the ERS-7.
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
      floor_sides_m: with a rough floor, flat shoulders this wide (m) on both sides of the
        height field (`TERRAIN_SIDE_NAMES`: boxes whose tops lie at z = 0, the floor's level,
        colliding as the height field does, with its friction), so that a robot that turns
        off the 1 m wide field walks on on flat floor instead of off a ledge of h; 0 (the
        default, every study before 2026-12-22): none, the plane z = -h beside the field.
      contact_buffer: MuJoCo Warp only: its contact and constraint buffers as a multiple of
        the most one world can need (`mjwarp.contact_capacity`); below 1 an overflow is
        possible and stops the run. The model itself is unchanged.
      probe: add a chest distance probe (`PROBE_NAME`): a MuJoCo rangefinder on a site at the
        front of the trunk, half a body length ahead of its origin and PROBE_DROP_M below
        it, looking PROBE_PITCH_DEG below the trunk's forward axis, as the ERS-7's chest
        infrared distance sensor (PSD; Webots device "PRM:/p1-Sensor:p1"). Its reading (m,
        -1 when nothing is hit) is the `probe` field of the sensor data; the physics is
        unchanged (docs/closed-loop.md#senses).
      warp_graph: MuJoCo Warp only: "graph" (a CUDA graph per sample period, replayed; the
        default on a GPU, None) or "none" (every kernel launched from Python; measured in
        docs/benchmarks.md). The model itself is unchanged.
      warp_deterministic: MuJoCo Warp only: its deterministic mode (`DeterminismType.ALL`:
        stable contact order, canonical constraint rows, order-invariant atomics), so that a
        rerun on a GPU is bitwise the same; its cost is in docs/benchmarks.md.
    """

    timestep_s: float | None = None
    iterations: int | None = None
    ls_iterations: int | None = None
    paw: str = "webots"
    servo: str = "webots"
    contact: str = "mujoco"
    rough_floor_mm: float = 0.0
    floor_sides_m: float = 0.0
    contact_buffer: float = 1.0
    warp_graph: str | None = None
    warp_deterministic: bool = False
    robot: str = robot_lib.DEFAULT
    probe: bool = False

    def __post_init__(self):
        for name, allowed in (("paw", PAWS), ("servo", SERVOS), ("contact", CONTACTS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}: must be one of {allowed}, got {getattr(self, name)!r}")
        if not self.rough_floor_mm >= 0:
            raise ValueError(f"rough_floor_mm: must be >= 0, got {self.rough_floor_mm!r}")
        if not self.floor_sides_m >= 0:
            raise ValueError(f"floor_sides_m: must be >= 0, got {self.floor_sides_m!r}")
        if self.floor_sides_m > 0 and not self.rough_floor_mm > 0:
            raise ValueError(f"floor_sides_m: shoulders beside the rough floor need one "
                             f"(rough_floor_mm > 0), got {self.floor_sides_m!r} and none")
        if not self.contact_buffer > 0:
            raise ValueError(f"contact_buffer: must be > 0, got {self.contact_buffer!r}")
        if self.warp_graph not in (None, "graph", "none"):
            raise ValueError(f"warp_graph: must be graph or none, got {self.warp_graph!r}")


# --- randomised worlds (mjx_gait.sim.worlds) ---

AGGREGATES = ("mean", "worst", "quantile")
FALL_RULES = ("any", "aggregate")
RESAMPLES = ("generation", "fixed")
RANGES = ("friction", "mass_scale", "servo_scale")


@dataclasses.dataclass(frozen=True)
class WorldSpec:
    """How many worlds, what they perturb and how a genome's K results become one.

    Attributes:
      count: K, worlds per genome (>= 1).
      friction, mass_scale, servo_scale: (lo, hi) uniform ranges, or None (nominal).
      roughness_mm: height h (mm) of the rough floor, 0 for the flat plane.
      aggregate: "mean", "worst" (max vibration, min velocity, min WSM) or "quantile" (the
        `quantile` on the bad side: the q-quantile of velocity and WSM, the (1 - q)-quantile of
        vibration; linear interpolation between worlds).
      quantile: q in [0, 1] for "quantile".
      fall_rule: "any" (fallen in any world: fallen) or "aggregate" (fallen when the share of
        worlds fallen exceeds what the aggregate lets go: 1/2 for mean, q for quantile, 0 for
        worst).
      resample: "generation" (new worlds every generation) or "fixed" (the same K worlds all run).
    """

    count: int = 1
    friction: tuple | None = None
    mass_scale: tuple | None = None
    servo_scale: tuple | None = None
    roughness_mm: float = 0.0
    aggregate: str = "mean"
    quantile: float = 0.1
    fall_rule: str = "any"
    resample: str = "generation"

    def __post_init__(self):
        if self.count < 1:
            raise ValueError(f"count: must be >= 1, got {self.count}")
        for name, allowed in (("aggregate", AGGREGATES), ("fall_rule", FALL_RULES),
                              ("resample", RESAMPLES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}: must be one of {allowed}, got {getattr(self, name)!r}")
        for name in RANGES:
            r = getattr(self, name)
            if r is not None and not (len(r) == 2 and 0 < r[0] <= r[1]):
                raise ValueError(f"{name}: must be [lo, hi] with 0 < lo <= hi, got {r!r}")
        if not self.roughness_mm >= 0:
            raise ValueError(f"roughness_mm: must be >= 0, got {self.roughness_mm}")
        if not 0.0 <= self.quantile <= 1.0:
            raise ValueError(f"quantile: must be in [0, 1], got {self.quantile}")
        if self.count > 1 and not self.randomized:
            raise ValueError(f"count: {self.count} worlds with nothing randomised would be "
                             "identical (set a range or roughness_mm)")

    @property
    def randomized(self) -> bool:
        """Whether any quantity is randomised (else every world is the nominal one)."""
        return any(getattr(self, n) is not None for n in RANGES) or self.roughness_mm > 0

    @property
    def active(self) -> bool:
        """False for nothing randomised (then K = 1): today's single nominal world, bit for bit."""
        return self.randomized

    def physics_options(self, options: PhysicsOptions) -> PhysicsOptions:
        """`options` with the rough floor these worlds need (unchanged without roughness)."""
        if self.roughness_mm > 0:
            return dataclasses.replace(options, rough_floor_mm=float(self.roughness_mm))
        return options


# --- objectives (mjx_gait.sim.objectives) ---

OBJECTIVES = ("vibration", "velocity", "wsm")
"""The paper's objectives, the default ``objectives:``."""
WSM_DEFINITIONS = ("contact", "hull")
ACCELEROMETERS = (WEBOTS, "instant")


@dataclasses.dataclass(frozen=True)
class MeasureOptions:
    """How two objectives are measured (docs/fidelity.md gives the sources and the effect).

    Attributes:
      wsm: "contact" (the paper's words: the polygon of the paws in contact at each sample;
        with fewer than 3 paws down, minus the distance to their segment / point) or "hull"
        (the hull of all 4 paws, touching or not).
      accelerometer: "webots" (what the paper's simulator returns: -g + (v_now - v_prev) /
        sample period at the sensor point, world frame, rotated into the sensor frame: the mean
        acceleration over each 30 ms) or "instant" (MuJoCo's instantaneous accelerometer).
    """

    wsm: str = "contact"
    accelerometer: str = "webots"

    def __post_init__(self):
        if self.wsm not in WSM_DEFINITIONS:
            raise ValueError(
                f"wsm: must be one of {', '.join(WSM_DEFINITIONS)}, got {self.wsm!r}")
        if self.accelerometer not in ACCELEROMETERS:
            raise ValueError(f"accelerometer: must be one of {', '.join(ACCELEROMETERS)}, "
                             f"got {self.accelerometer!r}")


@dataclasses.dataclass(frozen=True)
class Objective:
    """One objective of :data:`REGISTRY`.

    Attributes:
      name: its key (the config's ``objectives:``, results.csv's column).
      unit: the unit it is reported in ("1": dimensionless).
      direction: "min" or "max" (the optimisers minimise ``sign * value``, :func:`signs`).
      label: a short human name for tables and axes.
      fn: ``fn(measures) -> (...)``: its value from the :class:`Measures`.
      weight_key: results.csv's weight column for it (w_a, w_v, w_wsm for the paper's).
      reference: the default Tchebycheff reference F_i on the minimised ``m_i = sign * value``
        (the paper's F = (0, -150, -65) for its three; ``scalarize.reference``).
      nadir: the default normalised-Tchebycheff nadir on ``m_i`` (``scalarize.nadir``; the
        ideal defaults to the reference).
      hv_reference: the hypervolume reference point on ``m_i`` (a bad, reachable value).
      digits: decimals shown in results.md / report.html.
    """

    name: str
    unit: str
    direction: str
    label: str
    fn: Callable
    weight_key: str
    reference: float
    nadir: float
    hv_reference: float
    digits: int = 2

    @property
    def sign(self) -> float:
        return 1.0 if self.direction == "min" else -1.0

    @property
    def axis_label(self) -> str:
        """``"velocity (mm/s)"``."""
        return f"{self.label} ({self.unit})"


REGISTRY: dict = {}
"""objective name -> :class:`Objective`; :func:`register` adds one."""


def register(obj: Objective) -> Objective:
    if obj.direction not in ("min", "max"):
        raise ValueError(f"{obj.name}: direction must be 'min' or 'max', got {obj.direction!r}")
    REGISTRY[obj.name] = obj
    return obj


for _o in (
    Objective("vibration", "g", "min", "vibration", lambda m: m.vibration, "w_a",
              0.0, 1.5, 2.0, 4),
    Objective("velocity", "mm/s", "max", "velocity", lambda m: m.velocity, "w_v",
              -150.0, 0.0, 0.0, 1),
    Objective("wsm", "mm", "max", "WSM", lambda m: m.wsm, "w_wsm", -65.0, 100.0, 100.0, 1),
    # mechanical work over weight x forward distance; 0 ideal, a slow gait ~5-20
    Objective("cost_of_transport", "1", "min", "cost of transport",
              lambda m: m.cost_of_transport, "w_cot", 0.0, 20.0, 50.0, 3),
    # |heading change| / duration: 0 walks straight
    Objective("yaw_rate", "deg/s", "min", "|yaw rate|", lambda m: abs(m.yaw_rate),
              "w_yaw", 0.0, 30.0, 60.0, 2),
    Objective("paw_slip", "mm/s", "min", "paw slip", lambda m: m.stance_slip, "w_slip",
              0.0, 100.0, 200.0, 1),
    # the signed heading change / duration, left (counter-clockwise) positive, maximised: a
    # left-turning gait (its right turn is the steering's mirror, docs/closed-loop.md)
    Objective("turn_rate", "deg/s", "max", "turn rate", lambda m: m.yaw_rate, "w_turn",
              -30.0, 0.0, 0.0, 2),
):
    register(_o)


def check_names(names) -> tuple:
    """`names` as a tuple of known, distinct objective names, at least 2.

    Raises:
      ValueError: one line, "objectives: ..." (an unknown name lists the known ones).
    """
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ValueError(f"objectives: must be a list of objective names (known: "
                         f"{', '.join(REGISTRY)}), got {names!r}")
    names = tuple(names)
    for n in names:
        if n not in REGISTRY:
            raise ValueError(f"objectives: unknown objective {n!r} (known: "
                             f"{', '.join(REGISTRY)})")
    if len(names) < 2:
        raise ValueError(f"objectives: need at least 2 objectives, got {list(names)!r}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"objectives: duplicate objective(s) {', '.join(dup)}")
    return names


def specs(names=OBJECTIVES) -> tuple:
    """The :class:`Objective` s of `names`, in order."""
    return tuple(REGISTRY[n] for n in names)


def signs(names=OBJECTIVES) -> np.ndarray:
    """(M,) float32: +1 for a minimised objective, -1 for a maximised one (reported -> m;
    the paper's three: (1, -1, -1), larger is worse in every column of m)."""
    return np.array([REGISTRY[n].sign for n in names], np.float32)


# --- the CPG's knee rule (mjx_gait.sim.cpg) ---

KNEE_SWING_DEG = 30.0
"""Knee flexion added at mid-swing (z = -1), degrees; not a gene.

The design asks 20-35 deg for 2-3 cm of clearance. Back-of-envelope (shin ~0.066 m turning about a
still knee, thigh vertical): 30 deg lifts the paw ~1.5 cm at K = 10 deg to ~3 cm at K = 45 deg.
"""
KNEE_LIFTS = ("amplitude", "fixed")
KNEE_LIFT = "amplitude"
"""How far the knee flexes in swing: "fixed" (KNEE_SWING_DEG at mid-swing, whatever the gait)
or "amplitude" (the pair's hip amplitude A / 2: the group's raw, un-normalised Hopf oscillator
has amplitude sqrt(mu) = A / 2 on both of its outputs, so a knee driven by -z moves as much as
the hip; a genome with A ~ 0 then keeps its paws down). docs/fidelity.md measures both."""


def check_knee_lift(knee_lift):
    """Raises ValueError unless `knee_lift` is one of KNEE_LIFTS."""
    if knee_lift not in KNEE_LIFTS:
        raise ValueError(f"knee_lift: must be one of {KNEE_LIFTS}, got {knee_lift!r}")
