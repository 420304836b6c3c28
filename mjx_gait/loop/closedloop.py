"""Closed-loop CPG: the oscillators and a supervisor integrated with the physics, sample by sample.

`physics.controls` computes a whole evaluation's joint targets before the physics runs (open
loop). Here the CPG network, its parameters and a supervisor advance together with the robot:
at every 30 ms sample the supervisor reads what the robot senses (`Sensed`: body attitude and
heading from the torso quaternion, accelerometer, paw contacts, position) and returns a
`Command` (the 7 genes it wants and a steering input s in [-1, 1]); the next sample period's
targets come from the CPG integrated on the current parameters, which follow the command by a
first-order transition (`LoopOptions.tau_s`), so a change of gait or steering is smooth. The
Hopf network of `sim/cpg.py` (its Euler step, 1 ms, of the gait family `LoopOptions.gait`,
the crawl by default) and the output map are those of the open loop, so a constant supervisor
gives the open-loop targets of that gait (tests/test_closedloop.py).

Per physics step j of a sample period (stride = CPG steps per physics step)::

    genome <- genome + a (command.genome - genome),   a = 1 - exp(-dt / tau_s)   (same for s)
    target  = output(u, genome, s, dknee)              (degrees, then radians, then the
                                                         robot's model signs: `model_signs`)
    u       <- u advanced by `stride` Euler steps at genome's w_sw
    ctrl    = target (servo "position") or the Webots rate-limited reference of it

Steering (Matos & Santos, IROS 2010, docs/closed-loop.md): s scales the hip amplitude of the
right legs by (1 + g s) and of the left legs by (1 - g s), g = `LoopOptions.steer_gain`; the
swing knee lift keeps the genome's A. s > 0 lengthens the right stride: the robot turns left
(positive yaw, counter-clockwise seen from above).

Posture feedback (`LoopOptions.roll_gain`, `pitch_gain`, off by default): each knee target
gets dknee = roll_gain * roll * (+1 left, -1 right) - pitch_gain * pitch * (+1 fore, -1 hind)
(degrees per degree, clipped to +-`feedback_max_deg`), from the last sample: the low side's
knees extend, the high side's flex (roll > 0 lifts the left side, pitch > 0 lowers the nose).

Across gait families (`LoopOptions.families`, docs/closed-loop.md#switching-across-gait-
families): the network's lags and duty are traced (`cpg.TracedGait`) and follow the commanded
family (`Command.family`) by the same first-order transition, each lag the shorter way round;
the Hopf coupling (optionally boosted for a while after a change: `relock_gain`) re-locks the
oscillators to the new phase relations. Empty `families`: the static path above, unchanged.

Backends: `loop/mjxloop.py`'s `mjx_rollout` (one `lax.scan` over the samples, physics
substeps inside: one compiled program, the GPU path) and `loop/chunked.py`'s `ChunkedSim`
(MuJoCo C: `mujoco.rollout` over one sample period per robot, the CPG and supervisor on the
host in between, the solver warm start carried over, so the chunks join exactly). The legs'
geometry of the posture terms is `loop/legs.py`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from mjx_gait.loop import senses as senses_lib
from mjx_gait.loop.legs import FORE, LEFT, paw_height_knee
from mjx_gait.sim import cpg, model, objectives, physics
from mjx_gait.sim import robot as robot_lib
from mjx_gait.sim import gaits as gaits_lib
from mjx_gait.sim.genome import NUM_GENES, W_SW


@dataclasses.dataclass(frozen=True)
class LoopOptions:
    """How commands become joint targets.

    Attributes:
      tau_s: time constant (s) of the transition of the genes and of s toward the command.
      steer_gain: g, the hip-amplitude change per unit steering (dimensionless).
      roll_gain, pitch_gain: posture feedback into the knees, degrees of knee per degree of
        body roll / pitch (0: the paper's open-loop CPG).
      feedback_max_deg: clip of the feedback's knee change (degrees).
      paw_height: share c in [0, 1] of the knee change that keeps the paw's depth below the
        hip constant over the hip sweep (`paw_height_knee`; 0: the genome's K in stance).
      knee_lift, knee_swing_deg: as `cpg.states_to_targets`.
      servo: "webots" (rate-limited reference, `physics.webots_reference`) or "position".
      gait: the CPG's gait family (`sim/gaits.py`: its phases and duty; the network's locked
        start, coupling and stance speed): the closed loop's counterpart of `cpg.gait`.
      families: the gait families a supervisor may command (`Command.family` indexes this
        tuple of `sim/gaits.py` names). Empty (default): the one static family `gait`, the
        program as before the option existed. Non-empty: the network's gait is traced data
        (`cpg.TracedGait`), the loop starts on `gait` (one of `families`), and the phase lags
        and duty move to a commanded family's by the transition of the genes
        (docs/closed-loop.md#switching-across-gait-families).
      relock_gain, relock_s: the optional re-locking aid (families only): for `relock_s`
        seconds after the commanded family changes the coupling is `relock_gain` x
        `cpg.COUPLING_C`; 1.0 (default) is off, the natural coupling throughout.
      senses: None (default: the ideal senses, the program as before the option existed) or
        a `senses.Senses` sensor model (IMU noise, latency, paw-contact dropouts) that the
        supervisor and the posture feedback read through (`senses.for_robot`: a robot's own,
        scaled; docs/closed-loop.md#real-senses).
      robot: None (default: the simulator's robot, which `ChunkedSim` / `mjx_rollout` bind
        with `bind_robot`; called directly, the default robot, the ERS-7) or the
        `sim.robot.Robot` the loop drives: its joint signs (CPG angle -> model angle, as
        `physics.controls`), servo constants, stand (the settle phase) and leg geometry
        (`loop/legs.py`, `paw_height`) (docs/closed-loop.md#on-any-robot).
    """

    tau_s: float = 0.5
    steer_gain: float = 0.5
    roll_gain: float = 0.0
    pitch_gain: float = 0.0
    feedback_max_deg: float = 15.0
    paw_height: float = 0.0
    knee_lift: str = cpg.KNEE_LIFT
    knee_swing_deg: float = cpg.KNEE_SWING_DEG
    servo: str = "webots"
    gait: str = gaits_lib.DEFAULT
    families: tuple = ()
    relock_gain: float = 1.0
    relock_s: float = 1.5
    senses: Any = None
    robot: Any = None

    def __post_init__(self):
        cpg.check_knee_lift(self.knee_lift)
        if not isinstance(self.gait, str):
            raise ValueError(f"gait: one gait name per closed loop, got {self.gait!r}")
        gaits_lib.check(self.gait)
        self._check_families()
        if not self.tau_s > 0:
            raise ValueError(f"tau_s: must be > 0 s, got {self.tau_s!r}")
        if not 0 <= self.steer_gain <= 1:
            raise ValueError(f"steer_gain: must be in [0, 1], got {self.steer_gain!r}")
        if not 0 <= self.paw_height <= 1:
            raise ValueError(f"paw_height: must be in [0, 1], got {self.paw_height!r}")
        if not self.feedback_max_deg >= 0:
            raise ValueError(f"feedback_max_deg: must be >= 0, got {self.feedback_max_deg!r}")
        if self.servo not in model.SERVOS:
            raise ValueError(f"servo: must be one of {model.SERVOS}, got {self.servo!r}")
        if not self.relock_gain > 0:
            raise ValueError(f"relock_gain: must be > 0 (1 = off), got {self.relock_gain!r}")
        if not self.relock_s >= 0:
            raise ValueError(f"relock_s: must be >= 0 s, got {self.relock_s!r}")
        if self.senses is not None and not isinstance(self.senses, senses_lib.Senses):
            raise ValueError(f"senses: must be None or a senses.Senses, got {self.senses!r}")
        if self.robot is not None and not isinstance(self.robot, robot_lib.Robot):
            raise ValueError(f"robot: must be None or a sim.robot.Robot, got {self.robot!r}")
        if self.relock_gain != 1.0 and not self.families:
            raise ValueError(f"relock_gain: the re-locking aid needs families (a switch across "
                             f"gait families), got relock_gain={self.relock_gain!r} and none")

    def _check_families(self):
        fam = self.families
        if isinstance(fam, list):
            fam = tuple(fam)
            object.__setattr__(self, "families", fam)  # hashable (ChunkedSim caches on opts)
        if not isinstance(fam, tuple):
            raise ValueError(f"families: must be a tuple of gait names, got {fam!r}")
        for n in fam:
            if n not in gaits_lib.TABLE:
                raise ValueError(f"families: must name gaits of {', '.join(gaits_lib.NAMES)}, "
                                 f"got {n!r}")
        if len(set(fam)) != len(fam):
            raise ValueError(f"families: lists a gait twice, got {fam!r}")
        if fam and self.gait not in fam:
            raise ValueError(f"families: must include gait {self.gait!r} (the loop starts on "
                             f"it), got {fam!r}")


class Sensed(NamedTuple):
    """What the supervisor reads at a sample (one robot; scalars unless shaped).

    roll, pitch, yaw: degrees (Z-Y-X Euler angles of the torso quaternion; yaw in (-180, 180],
    counter-clockwise from the world +x seen from above). acc: (3,) m/s^2, the torso
    accelerometer (gravity included, torso frame). contact: (4,) bool, paws (LF, RF, LH, RH)
    pressing the floor harder than `objectives.CONTACT_FORCE_N`. pos: (2,) m, the COM on the
    floor (an ideal position sensor: odometry or an external tracker). vel: (3,) m/s, the IMU
    point's world velocity. t: s since the gait started. paw_pos: (4, 3) m, the paws' world
    positions (legs' kinematics on top of the position sensor). probe: m, the chest distance
    probe's reading (`model.PhysicsOptions.probe`; -1 when nothing is hit or there is no
    probe). docs/closed-loop.md#senses derives the evolved supervisor's signals from these.
    """

    roll: jax.Array
    pitch: jax.Array
    yaw: jax.Array
    acc: jax.Array
    contact: jax.Array
    pos: jax.Array
    vel: jax.Array
    t: jax.Array
    paw_pos: jax.Array | None = None
    probe: jax.Array | None = None


class Command(NamedTuple):
    """What a supervisor asks: genome (7,) (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw; degrees,
    rad/s) and steer () in [-1, 1] (clipped); optionally family () int32, an index into
    `LoopOptions.families` (clipped to it; None: stay on the current one; needs families),
    and tau_s () seconds, this robot's transition time constant for this command (genes,
    steering and the family's lags and duty; None: `LoopOptions.tau_s`)."""

    genome: jax.Array
    steer: jax.Array
    family: Any = None
    tau_s: Any = None


class Supervisor(NamedTuple):
    """A supervisor: two pure functions of its per-robot `params` pytree (vmapped over robots).

    init(params) -> state;  step(params, state, sensed) -> (state, Command).
    """

    init: Callable[[Any], Any]
    step: Callable[[Any, Any, Sensed], tuple[Any, Command]]


class LoopState(NamedTuple):
    """The controller's state between samples (one robot): u (4, 2) the CPG network, genome (7,)
    and steer () the current (transitioning) parameters, q (8,) the servo reference (rad),
    sup the supervisor's state, k () the index of the next sample period. With
    `LoopOptions.families` (else None): family () int32 the commanded family's index, phases
    (4,) and duty () the network's current (transitioning) lift-off lags (periods, not
    wrapped) and duty, since () seconds since the commanded family last changed (inf before
    any change). With `LoopOptions.senses` (else None): senses, the `senses.SenseState`."""

    u: jax.Array
    genome: jax.Array
    steer: jax.Array
    q: jax.Array
    sup: Any
    k: jax.Array
    family: Any = None
    phases: Any = None
    duty: Any = None
    since: Any = None
    senses: Any = None


def yaw_deg(quat):
    """Heading (degrees) of unit quaternions (..., 4) (w, x, y, z): the yaw of Z-Y-X angles."""
    w, x, y, z = (quat[..., i] for i in range(4))
    return jnp.degrees(jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def sense(row, slices: dict, t) -> Sensed:
    """`Sensed` from one sample's sensor data row (nsensordata,) (`model.sensor_slices`)."""
    f = model.split_sensordata(row, slices)
    roll, pitch = objectives.roll_pitch_deg(f["torso_quat"])
    return Sensed(roll=roll, pitch=pitch, yaw=yaw_deg(f["torso_quat"]),
                  acc=f["accelerometer"], contact=f["touch"] > objectives.CONTACT_FORCE_N,
                  pos=f["com"][:2], vel=f["imu_vel"], t=jnp.asarray(t, row.dtype),
                  paw_pos=f["paw_pos"],
                  probe=f["probe"][0] if "probe" in f else jnp.asarray(-1.0, row.dtype))


def leg_targets(u, genome, steer, dknee, opts: LoopOptions):
    """CPG output map with steering and knee feedback: (4, 2) targets in degrees.

    u: (4, 2) oscillator states; genome: (7,); steer: () s; dknee: (4,) degrees. With s = 0 and
    dknee = 0 this is `cpg.states_to_targets` (the same arithmetic, bit for bit).
    """
    pair = cpg._PAIR
    amp = genome[0:2][pair]
    amp_leg = amp * (1.0 - opts.steer_gain * steer * LEFT)
    knee0 = genome[2:4][pair] + dknee
    offset = genome[4:6][pair]
    x, z = u[..., 0], u[..., 1]
    hip = offset + cpg._HIP_SIGN * (0.5 * amp_leg) * x
    lift = 0.5 * amp if opts.knee_lift == "amplitude" else opts.knee_swing_deg
    flex = lift * jnp.maximum(-z, 0.0)
    if opts.paw_height:  # the swing lift where it flexes more than the height-keeping knee
        comp = paw_height_knee(hip, offset, knee0, _robot(opts)) - knee0
        flex = jnp.maximum(flex, opts.paw_height * comp)
    knee = knee0 + flex
    return jnp.stack([hip, knee], axis=-1)


def _robot(opts: LoopOptions):
    """The loop's robot: `opts.robot`, or (None) the default `PhysicsOptions`' (the ERS-7)."""
    return model.robot_of(model.PhysicsOptions()) if opts.robot is None else opts.robot


def bind_robot(opts: LoopOptions, robot) -> LoopOptions:
    """`opts` driving `robot` (a simulator's, `sim.robot.Robot`): robot None is filled in; a
    different robot is refused (the loop's signs and servo would not be the model's).

    Raises:
      ValueError: `opts.robot` is another robot than the simulator's.
    """
    if opts.robot is None:
        return dataclasses.replace(opts, robot=robot)
    if opts.robot != robot:
        raise ValueError(f"LoopOptions.robot: {opts.robot.name!r} is not the simulator's robot "
                         f"{robot.name!r}")
    return opts


def model_signs(target, robot):
    """Targets (..., 8) in the CPG's joint signs -> the robot's model angles (`Robot.signs`),
    as `physics.controls` turns them; identity signs (the ERS-7): `target` itself."""
    if robot.identity_signs:
        return target
    return target * jnp.asarray(robot.sign_array, target.dtype)


def knee_feedback(sensed: Sensed, opts: LoopOptions):
    """(4,) knee change (degrees) of the posture feedback from the sensed roll and pitch."""
    d = opts.roll_gain * sensed.roll * LEFT - opts.pitch_gain * sensed.pitch * FORE
    return jnp.clip(d, -opts.feedback_max_deg, opts.feedback_max_deg)


def plan_block(supervisor: Supervisor, opts: LoopOptions, timing: physics.Timing, params,
               state: LoopState, row, slices: dict):
    """One sample period of controls for one robot, from the sensor row at its start.

    Args:
      supervisor, opts, timing: static.
      params: the supervisor's params (one robot).
      state: `LoopState` before the period.
      row: (nsensordata,) sensor data at the sample that starts the period.
      slices: `model.sensor_slices`.

    Returns:
      (state after the period, ctrl (steps_per_sample, 8) radians, log): log holds the
      command's steer and genome, the current steer and genome at the period's start,
      dknee (4,), the supervisor's state after its step and family () int32, the commanded
      family's index (0 without `opts.families`), for plots and tests. With families also
      phases (4,) and duty () of the network at the period's start (phases mod 1), and z
      (steps_per_sample, 4) the oscillators' z at each physics step's target (lift-off = z
      crossing 0 downward: `measures.liftoff_lags`). With `opts.senses` also seen, the
      readings the controller got ({roll, pitch, yaw, acc (3,), contact (4,)}).
    """
    sensed = sense(row, slices, state.k * timing.sample_period_s)
    if opts.senses is None:  # the ideal senses: the program as before the option existed
        return _plan(supervisor, opts, timing, params, state, sensed)
    sensed, sst = senses_lib.observe(opts.senses, timing.sample_period_s, state.senses, sensed)
    new, ctrl, log = _plan(supervisor, opts, timing, params, state, sensed)
    log["seen"] = {f: getattr(sensed, f) for f in ("roll", "pitch", "yaw", "acc", "contact")}
    return new._replace(senses=sst), ctrl, log


def _plan(supervisor, opts, timing, params, state, sensed):
    """`plan_block` from what the controller reads (`Sensed`)."""
    sup, cmd = supervisor.step(params, state.sup, sensed)
    dtype = state.genome.dtype
    cmd_genome = jnp.asarray(cmd.genome, dtype)
    cmd_steer = jnp.clip(jnp.asarray(cmd.steer, dtype), -1.0, 1.0)
    dknee = knee_feedback(sensed, opts) if (opts.roll_gain or opts.pitch_gain) else jnp.zeros(
        4, dtype)
    if cmd.tau_s is None:
        a = float(1.0 - np.exp(-timing.timestep_s / opts.tau_s))
    else:  # this robot's own transition time
        tau = jnp.maximum(jnp.asarray(cmd.tau_s, dtype), 1e-6)
        a = -jnp.expm1(-timing.timestep_s / tau)
    dt = jnp.asarray(physics.CPG_DT_S, dtype)
    if opts.families:
        return _plan_families(opts, timing, state, sup, cmd, cmd_genome, cmd_steer, dknee, a, dt)
    robot = _robot(opts)
    if cmd.family is not None:
        raise ValueError("Command.family: needs LoopOptions.families (the gait families a "
                         "supervisor may command)")

    def step(carry, _):
        u, genome, steer = carry
        genome = genome + a * (cmd_genome - genome)
        steer = steer + a * (cmd_steer - steer)
        target = model_signs(jnp.radians(leg_targets(u, genome, steer, dknee, opts).reshape(8)),
                             robot)
        w_sw = genome[W_SW]
        u = lax.fori_loop(0, timing.cpg_stride,
                          lambda _, v: cpg._euler_step(v, w_sw, dt, opts.gait), u)
        return (u, genome, steer), target

    log = {"cmd_steer": cmd_steer, "cmd_genome": cmd_genome, "steer": state.steer,
           "genome": state.genome, "dknee": dknee, "sup": sup,
           "family": jnp.zeros((), jnp.int32)}
    (u, genome, steer), target = lax.scan(step, (state.u, state.genome, state.steer), None,
                                          length=timing.steps_per_sample)
    ctrl = _servo(opts, timing, target, state.q)
    q = ctrl[-1]
    return LoopState(u, genome, steer, q, sup, state.k + 1), ctrl, log


def _servo(opts, timing, target, q):
    if model.is_webots(opts.servo):  # the open loop's own reference code, continued from q
        return physics.webots_reference(target[None], q, timing.timestep_s, _robot(opts))[0]
    return target


def _family_tables(opts: LoopOptions):
    """(F, 4) lift-off lags and (F,) duties of `opts.families`, float32."""
    table = [gaits_lib.TABLE[f] for f in opts.families]
    return (np.array([g.phases for g in table], np.float32),
            np.array([g.duty for g in table], np.float32))


def wrap_periods(d):
    """Phase differences (periods) wrapped into [-0.5, 0.5): the shorter way round."""
    return (d + 0.5) % 1.0 - 0.5


def _plan_families(opts, timing, state, sup, cmd, cmd_genome, cmd_steer, dknee, a, dt):
    """`plan_block` with the gait as traced data: the lags and duty follow the commanded
    family by the genes' first-order transition (each lag the shorter way round); the Hopf
    coupling, at relock_gain x COUPLING_C for relock_s after a change, pulls the
    oscillators to the new phase relations."""
    dtype = state.genome.dtype
    robot = _robot(opts)
    phases_t, duty_t = _family_tables(opts)
    nfam = len(opts.families)
    if cmd.family is None:
        family = state.family
    else:
        family = jnp.clip(jnp.asarray(cmd.family).astype(jnp.int32), 0, nfam - 1)
    since = jnp.where(family != state.family, 0.0, state.since).astype(dtype)
    tgt_phases = jnp.asarray(phases_t, dtype)[family]
    tgt_duty = jnp.asarray(duty_t, dtype)[family]
    gain = jnp.where(since < opts.relock_s, opts.relock_gain, 1.0).astype(dtype)
    c = cpg.COUPLING_C * gain

    def step(carry, _):
        u, genome, steer, phases, duty = carry
        genome = genome + a * (cmd_genome - genome)
        steer = steer + a * (cmd_steer - steer)
        phases = phases + a * wrap_periods(tgt_phases - phases)
        duty = duty + a * (tgt_duty - duty)
        target = model_signs(jnp.radians(leg_targets(u, genome, steer, dknee, opts).reshape(8)),
                             robot)
        w_sw = genome[W_SW]
        gait = cpg.TracedGait(phases, duty)
        z = u[:, 1]
        u = lax.fori_loop(0, timing.cpg_stride,
                          lambda _, v: cpg._traced_euler_step(v, w_sw, dt, gait, c), u)
        return (u, genome, steer, phases, duty), (target, z)

    log = {"cmd_steer": cmd_steer, "cmd_genome": cmd_genome, "steer": state.steer,
           "genome": state.genome, "dknee": dknee, "sup": sup, "family": family,
           "phases": state.phases % 1.0, "duty": state.duty}
    carry = (state.u, state.genome, state.steer, state.phases, state.duty)
    (u, genome, steer, phases, duty), (target, z) = lax.scan(
        step, carry, None, length=timing.steps_per_sample)
    log["z"] = z
    ctrl = _servo(opts, timing, target, state.q)
    since = since + timing.sample_period_s
    return (LoopState(u, genome, steer, ctrl[-1], sup, state.k + 1, family, phases, duty, since),
            ctrl, log)


def start(supervisor: Supervisor, opts: LoopOptions, timing: physics.Timing, genomes, params):
    """The settle phase's controls and the controller state at the gait start, for a batch.

    The robot ramps from the stand to the first target of `genomes` (N, 7) and holds it,
    exactly as in `physics.controls` (the same code: its first `num_pre` rows, of the gait
    `opts.gait`, on the loop's robot: its stand, signs and servo), and the CPG starts on that gait's locked state (with `opts.families`, the
    state also holds that family's index, lags and duty). With `opts.families`, params may hold
    start_family (N,) int32, an index into the families per robot: that robot settles and its
    CPG starts on that family instead (the family of its first gait; an evolved supervisor
    starts on its fast gait's, `policy.params`).

    Returns:
      (pre (N, num_pre, 8) radians, LoopState batched over N).
    """
    genomes = jnp.asarray(genomes, jnp.float32)
    if genomes.ndim != 2 or genomes.shape[-1] != NUM_GENES:
        raise ValueError(f"genomes: must have shape (N, {NUM_GENES}); got {genomes.shape}")
    one = dataclasses.replace(timing, seconds=timing.sample_period_s)

    def settle(gait):
        return (physics.controls(genomes, one, opts.knee_swing_deg, opts.knee_lift, opts.servo,
                                 (gait,), robot=_robot(opts))[:, :timing.num_pre],
                jax.vmap(lambda g: cpg.locked_state(g[W_SW], gait))(genomes))

    first = params.get("start_family") if isinstance(params, dict) else None
    if first is not None and not opts.families:
        raise ValueError("params start_family: needs LoopOptions.families (the loop's gait "
                         "families to start on)")
    pre, u0 = settle(opts.gait)
    if first is not None:  # each robot settles and starts on its own family (its first gait's)
        first = jnp.clip(jnp.asarray(first, jnp.int32), 0, len(opts.families) - 1)
        for i, name in enumerate(opts.families):
            if name != opts.gait:
                pre_i, u0_i = settle(name)
                pre = jnp.where((first == i)[:, None, None], pre_i, pre)
                u0 = jnp.where((first == i)[:, None, None], u0_i, u0)
    sup0 = jax.vmap(supervisor.init)(params)
    n = genomes.shape[0]
    zero = jnp.zeros((n,), genomes.dtype)
    state = LoopState(u0, genomes, zero, pre[:, -1], sup0, jnp.zeros((n,), jnp.int32))
    if opts.families:  # the start family's lags and duty, no change yet
        phases_t, duty_t = _family_tables(opts)
        i = (jnp.full((n,), opts.families.index(opts.gait), jnp.int32) if first is None
             else first)
        state = state._replace(
            family=i,
            phases=jnp.asarray(phases_t, genomes.dtype)[i],
            duty=jnp.asarray(duty_t, genomes.dtype)[i],
            since=jnp.full((n,), jnp.inf, genomes.dtype))
    if opts.senses is not None:  # each world's key, no reading yet
        state = state._replace(senses=senses_lib.init(opts.senses, n, genomes.dtype))
    return pre, state


