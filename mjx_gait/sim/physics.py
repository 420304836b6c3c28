"""Rollouts of a robot (default the ERS-7) under precomputed joint targets: MJX and MuJoCo C backends.

An evaluation is: ramp the servos from the nominal stand to the gait's first (phase-locked)
target, hold it briefly so the robot settles, then play `seconds` of CPG targets. The CPG is
open loop, so a whole batch's targets are computed before the physics runs. The rollout keeps
only what the objectives need: the sensor data at the start of the gait and every sample period
(30 ms) after it — never per-step physics states.

Shapes are static: a `Timing` fixes every step count before tracing.

Backends, same inputs and outputs (sensor data at the same steps):
  - `mjx`: `rollout_batch`, a `lax.scan` of `mjx.step` vmapped over the batch; pure JAX (the
    GPU path).
  - `warp`: MuJoCo Warp natively (`mjx_gait.sim.warpsim.WarpSim`: one `nworld = N` data, a
    CUDA graph per sample period), between the JAX stages like the host backend.
  - `mujoco`: `MujocoSim.rollout`, MuJoCo C's threaded `mujoco.rollout` on all cores, in
    float64; reached from jitted code through `jax.pure_callback` (`rollout_callback`).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import io
import os
import threading

import jax
import jax.numpy as jnp
import mujoco
import mujoco.rollout
import numpy as np

from mjx_gait.sim import backends, checks, cpg, model, mjwarp, worlds as worlds_lib


class _LazyMjx:
    """`mujoco.mjx`, imported on first use: its import is slow (MuJoCo Warp's, where
    warp-lang is installed; docs/design.md#compile-time) and the MuJoCo C backend never needs
    it."""

    def __getattr__(self, name):
        # mujoco.mjx prints "Failed to import warp" to stdout when the optional Warp backend
        # is absent; keep stdout clean for `--json` output.
        with contextlib.redirect_stdout(io.StringIO()):
            from mujoco import mjx as module
        globals()["mjx"] = module  # imported once: later lookups go to the module itself
        return getattr(module, name)


mjx = _LazyMjx()

CPG_DT_S = 1e-3  # the CPG is integrated at 1 ms (docs/design.md#the-cpg); physics steps are multiples of it


@dataclasses.dataclass(frozen=True)
class Timing:
    """Step counts of one evaluation, derived from durations (s) and the physics timestep (s).

    Attributes:
      seconds: gait duration measured by the objectives (s); the paper uses 12.
      sample_s: sensor sample period (s); the paper's "sensorial cycle" is 30 ms.
      ramp_s: blend from the nominal stand to the gait's first target (s), not measured.
      hold_s: hold of that first target before the gait starts (s), not measured.
      timestep_s: physics step (s), a multiple of 1 ms.
    """

    seconds: float = checks.DEFAULT_SECONDS
    sample_s: float = model.SAMPLE_S
    ramp_s: float = 0.5
    hold_s: float = 0.25
    timestep_s: float = 0.002

    def __post_init__(self):
        for name in ("seconds", "sample_s", "timestep_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("ramp_s", "hold_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if self.num_pre < 1:
            raise ValueError("ramp_s + hold_s: must cover at least one physics step")
        if abs(self.cpg_stride * CPG_DT_S - self.timestep_s) > 1e-9:
            raise ValueError(f"timestep_s: must be a multiple of 1 ms, got {self.timestep_s}")

    @property
    def cpg_stride(self) -> int:
        """CPG (1 ms) rows per physics step."""
        return max(1, round(self.timestep_s / CPG_DT_S))

    @property
    def steps_per_sample(self) -> int:
        """Physics steps per sample; the effective sample period is this times the timestep."""
        return max(1, round(self.sample_s / self.timestep_s))

    @property
    def sample_period_s(self) -> float:
        """The sample period actually used (s): 30 ms exactly when the timestep divides it."""
        return self.steps_per_sample * self.timestep_s

    @property
    def num_samples(self) -> int:
        """Sample periods in the gait (K); the rollout returns K + 1 samples."""
        return max(1, round(self.seconds / self.sample_period_s))

    @property
    def num_ramp(self) -> int:
        return round(self.ramp_s / self.timestep_s)

    @property
    def num_pre(self) -> int:
        """Physics steps before the gait starts (ramp + hold)."""
        return self.num_ramp + round(self.hold_s / self.timestep_s)

    @property
    def num_gait(self) -> int:
        return self.num_samples * self.steps_per_sample

    @property
    def num_steps(self) -> int:
        """All physics steps of one evaluation."""
        return self.num_pre + self.num_gait


def make_timing(seconds: float = checks.DEFAULT_SECONDS, options: model.PhysicsOptions | None = None,
                **timing) -> Timing:
    """Timing for `seconds` of gait at the options' (default: the model's) timestep, with the
    robot's settle (`Robot.ramp_s`, `hold_s`) unless `timing` names them."""
    options = options or model.PhysicsOptions()
    dt = options.timestep_s or float(model.load(options).opt.timestep)
    robot = model.robot_of(options)
    timing = {"ramp_s": robot.ramp_s, "hold_s": robot.hold_s, **timing}
    return Timing(seconds=seconds, timestep_s=dt, **timing)


def controls(genomes: jax.Array, timing: Timing, knee_swing_deg: float | None = None,
             knee_lift: str | None = None, servo: str = "position",
             gaits: tuple | None = None, robot=None) -> jax.Array:
    """Servo targets for every physics step of a batch of evaluations.

    Args:
      genomes: (N, 7) feasible genomes (degrees x6, rad/s), or (N, 8) gait-tagged rows (the
        genes and an index into `gaits`; `cpg.batch_joint_targets`).
      timing: step counts.
      knee_swing_deg: knee swing flexion (degrees) for knee_lift "fixed"; None: cpg's default.
      knee_lift: "amplitude" or "fixed" (see `cpg.KNEE_LIFT`); None: cpg's default.
      servo: "position" (the targets go to the servos as they are) or "webots" (each servo
        follows Webots' rate-limited P control of the target, `webots_reference`).
      gaits: gait names (`mjx_gait.sim.gaits`); None: the crawl.
      robot: the :class:`mjx_gait.sim.robot.Robot` (default the ERS-7): its standing pose, its
        joint signs (CPG angle -> model angle) and its servo constants.

    Returns:
      (N, timing.num_steps, 8) joint targets in radians, in the robot's actuator order: a
      smoothstep ramp from the nominal stand to the first gait target, a hold, then the CPG.
    """
    robot = model.ERS7 if robot is None else robot
    kwargs = {} if knee_swing_deg is None else {"knee_swing_deg": knee_swing_deg}
    if knee_lift is not None:
        kwargs["knee_lift"] = knee_lift
    if gaits is not None:
        kwargs["gaits"] = tuple(gaits)
    gait = cpg.batch_joint_targets(
        genomes, timing.num_gait * timing.timestep_s, CPG_DT_S, timing.cpg_stride, **kwargs
    )  # (N, num_gait, 4, 2) degrees
    num = genomes.shape[0]
    gait = jnp.radians(gait.reshape(num, timing.num_gait, 8))
    stand = jnp.radians(jnp.asarray(model.stand_pose_deg(robot).reshape(8), gait.dtype))
    if not robot.identity_signs:  # the CPG's signs -> the model's joint angles
        sign = jnp.asarray(robot.sign_array, gait.dtype)
        gait, stand = gait * sign, stand * sign
    first = gait[:, :1, :]
    s = jnp.arange(1, timing.num_ramp + 1, dtype=gait.dtype) / max(timing.num_ramp, 1)
    s = (s * s * (3.0 - 2.0 * s))[None, :, None]
    ramp = stand + s * (first - stand)
    hold = jnp.broadcast_to(first, (num, timing.num_pre - timing.num_ramp, 8))
    ctrl = jnp.concatenate([ramp, hold, gait], axis=1)
    if servo == "webots":
        ctrl = webots_reference(ctrl, stand, timing.timestep_s, robot)
    elif servo not in model.SERVOS:
        raise ValueError(f"servo: must be one of {model.SERVOS}, got {servo!r}")
    return ctrl


def webots_reference(target: jax.Array, q0: jax.Array, dt: float, robot=None) -> jax.Array:
    """The joint path of Webots' position control, for a stiff servo to track.

    Webots drives each motor at v = P (target - q), clipped to the motor's maxVelocity
    (`model.WEBOTS_SERVO_P`, `model.WEBOTS_MAX_VELOCITY`): a first-order lag of 1 / P = 0.1 s
    with a rate limit. Integrated here on the reference (open loop, as the CPG), step by step.

    Args:
      target: (N, T, 8) targets (rad), actuator order; q0: (8,) the start (rad).
      dt: physics step (s).
      robot: whose servo constants (`Robot.servo`; default the ERS-7's).

    Returns:
      (N, T, 8) reference positions (rad), row t after step t.
    """
    robot = model.ERS7 if robot is None else robot
    vmax = jnp.asarray(robot.max_velocity_array(), target.dtype)
    p = robot.servo.p

    def step(q, u):
        q = q + jnp.clip(p * (u - q), -vmax, vmax) * dt
        return q, q

    q = jnp.broadcast_to(q0, target[:, 0].shape)
    _, ref = jax.lax.scan(step, q, jnp.swapaxes(target, 0, 1))
    return jnp.swapaxes(ref, 0, 1)


@dataclasses.dataclass(frozen=True)
class MjxSim:
    """The MJX model and the common initial state (robot standing, paws on the floor).

    `mx_fast` is the same model with sensors disabled: the rollout uses it for the steps between
    samples and `mx` only for the last step of each sample period, so the sensors (the
    accelerometer needs an extra inverse-dynamics pass) are computed once per 30 ms, not at
    every step. Sensors do not feed back into the dynamics, so the trajectory is unchanged.
    """

    mx: mjx.Model
    mx_fast: mjx.Model
    d0: mjx.Data
    slices: dict
    timing: Timing
    targets: worlds_lib.Targets | None = None  # the randomised entries (`rollout_worlds`)

    @property
    def params(self) -> tuple:
        return (self.mx, self.mx_fast, self.d0)


def make_mjx(timing: Timing | None = None, options: model.PhysicsOptions | None = None) -> MjxSim:
    """Builds the MJX models (MJX's JAX engine); `options.timestep_s` defaults to the XML's
    (and timing's) step."""
    options = options or model.PhysicsOptions()
    m = model.load(options)
    if timing is None:
        timing = Timing(timestep_s=float(m.opt.timestep))
    if abs(m.opt.timestep - timing.timestep_s) > 1e-12:
        m = model.load(dataclasses.replace(options, timestep_s=timing.timestep_s))
    robot = model.robot_of(options)
    d = model.initial_data(m, robot)
    fast = copy.deepcopy(m)
    fast.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    dev = jax.local_devices()[0]  # this process's (jax.devices()[0] may be another host's)
    return MjxSim(mx=mjx.put_model(m, device=dev), mx_fast=mjx.put_model(fast, device=dev),
                  d0=mjx.put_data(m, d, device=dev), slices=model.sensor_slices(m, robot),
                  timing=timing, targets=worlds_lib.Targets.of(m, robot.trunk_body))


def batched(d0: mjx.Data, shape: tuple[int, ...]) -> mjx.Data:
    """The initial state of a batch of `shape` worlds: every field broadcast."""
    return jax.tree.map(lambda x: jnp.broadcast_to(x, shape + x.shape), d0)


def _scan_rollout(step_fast, step_sensors, d, ctrl: jax.Array, timing: Timing, unroll: int):
    """The rollout of a batch as one `lax.scan` over blocks of one sample period, the batch
    inside every step: `step_*(d, u) -> (d, overflow)` are `mjx.step` vmapped over the batch
    (`vmap_step`), `d` the batched initial state.

    The step is batched, not the scan: a vmapped scan re-batches its body until the carry's
    batched fields stop changing, which traces `mjx.step` several times over; this batches it
    once per vmap and computes the same (docs/design.md#compile-time).

    Args:
      ctrl: (N, num_steps, 8) targets in radians.

    Returns:
      (N, ..., K_samples + 1, nsensordata) sensor data at the gait start and after every
      sample period, `...` the batch's further axes (the worlds).
    """
    blocks, live = _blocks(ctrl, timing)

    def fast(d, x):
        u, ok = x
        new = step_fast(d, u)
        if live is not None:  # a padding step at the front leaves the state as it was
            new = new.replace(**{f: jnp.where(ok, getattr(new, f), getattr(d, f))
                                 for f in _STATE})
        return new, None

    def block(d, x):
        """Steps through one block of targets; sensors only on its last step."""
        u_block, ok = x
        d, _ = jax.lax.scan(fast, d, (u_block[:-1], ok[:-1]), unroll=unroll)
        d = step_sensors(d, u_block[-1])
        return d, d.sensordata

    ok = jnp.ones(blocks.shape[:2], bool) if live is None else live
    _, data = jax.lax.scan(block, d, (blocks, ok))
    return jnp.moveaxis(data, 0, -2)[..., -(timing.num_samples + 1):, :]


#: the fields of mjx.Data that a step reads from the step before (the rest it recomputes)
_STATE = ("qpos", "qvel", "act", "time", "qacc_warmstart", "ctrl", "mocap_pos", "mocap_quat")


def vmap_step(m, m_axes=None):
    """`mjx.step(m, d with ctrl u)` over a batch of states: (N,) with targets (N, 8), or with
    `m_axes` (the worlds' batched model fields) (N, K) states, the N targets shared by the K
    worlds. Returns `step(d, u) -> d`."""

    def step(m, d, u):
        return mjx.step(m, d.replace(ctrl=u))

    if m_axes is None:
        return jax.vmap(functools.partial(step, m))
    worlds = jax.vmap(step, in_axes=(m_axes, 0, None))
    return jax.vmap(lambda d, u: worlds(m, d, u))


def _blocks(ctrl: jax.Array, timing: Timing):
    """The targets as blocks of one sample period each, the pre-gait phase first: every block
    ends on the step whose sensors are read, so one traced block (one copy of the step's
    program, not two) runs the whole rollout. Where the pre-gait phase is not a whole number of
    sample periods, its first block starts with padding steps (masked: the state stays d0).

    Returns ((B, steps_per_sample, N, nu) targets, (B, steps_per_sample) bool or None where no
    step is padding)."""
    num, n = ctrl.shape[0], timing.steps_per_sample
    pad = -timing.num_pre % n
    if pad:
        ctrl = jnp.concatenate([jnp.broadcast_to(ctrl[:, :1], (num, pad) + ctrl.shape[2:]), ctrl],
                               axis=1)
    blocks = jnp.moveaxis(ctrl.reshape(num, -1, n, ctrl.shape[-1]), 0, 2)
    live = None if not pad else (jnp.arange(blocks.shape[0] * n) >= pad).reshape(-1, n)
    return blocks, live


def rollout_batch(params: tuple, ctrl: jax.Array, timing: Timing, unroll: int = 1) -> jax.Array:
    """MJX rollouts: ctrl (N, num_steps, 8) -> sensor data (N, K + 1, nsensordata).

    Pure and traceable; jit it (or the function that calls it) with `timing` static.

    Args:
      params: `MjxSim.params`: (model, model without sensors, initial state).
      ctrl: (N, num_steps, 8) targets in radians.
      timing: step counts (static).
      unroll: `lax.scan` unroll of the steps within a sample period (static).
    """
    mx, mx_fast, d0 = params
    return _scan_rollout(vmap_step(mx_fast), vmap_step(mx), batched(d0, ctrl.shape[:1]), ctrl,
                         timing, unroll)


def rollout_worlds(params: tuple, ctrl: jax.Array, worlds: worlds_lib.Worlds,
                   targets: worlds_lib.Targets, timing: Timing, unroll: int = 1) -> jax.Array:
    """MJX rollouts of N target sequences in each of K randomised worlds, in one batch.

    The models' randomised fields are batched over K (`worlds.mjx_model_fields`: in_axes 0 on
    those fields only, the rest shared), the targets over N; the initial state is the same in
    every world. The worlds are the inner vmap: MuJoCo Warp flattens nested vmaps into one
    batch of N * K worlds, world n * K + k, and reads a batched model field of K rows at world
    index mod K, which is world k only in this order (with the worlds outer, genome n of N = K
    got world n in every world).

    Args:
      params: `MjxSim.params` of the nominal model (with the rough floor if `worlds` has one).
      ctrl: (N, num_steps, 8) targets in radians.
      worlds: K worlds (`worlds.draw`).
      targets: `MjxSim.targets`.
      timing, unroll: as `rollout_batch` (static).

    Returns:
      (N, K, K_samples + 1, nsensordata) sensor data.
    """
    mx, mx_fast, d0 = params
    mxb, axes = worlds_lib.mjx_model_fields(mx, worlds, targets)
    mfb, faxes = worlds_lib.mjx_model_fields(mx_fast, worlds, targets)
    nw = next(a.shape[0] for a in worlds if a is not None)
    return _scan_rollout(vmap_step(mfb, faxes), vmap_step(mxb, axes),
                         batched(d0, (ctrl.shape[0], nw)), ctrl, timing, unroll)


BACKENDS = backends.NAMES


warp_available = mjwarp.warp_available
ContactOverflowError = mjwarp.ContactOverflowError
contact_capacity = mjwarp.contact_capacity


def resolve_backend(backend: str) -> str:
    """'auto' -> 'warp' on an NVIDIA GPU with warp-lang installed, 'mjx' on another GPU/TPU,
    'mujoco' (MuJoCo C, several times faster there) on a CPU."""
    name = backends.resolve(backend, jax.default_backend(), warp_available)
    record = backends.get(name)
    record.check()
    if record.verify is not None:
        record.verify()
    return name


class MujocoSim:
    """MuJoCo C backend: threaded `mujoco.rollout` of precomputed targets.

    Worlds are rolled out in groups of `group` so that the per-step state and sensor arrays that
    `mujoco.rollout` returns stay bounded (group x num_steps x ~75 float64); only the samples are
    kept. Each world runs its whole horizon in one call, so the solver warm start carries over
    from step to step exactly as in MJX.

    Args:
      timing: step counts; `timing.timestep_s` overrides the model's step.
      options: other physics overrides.
      nthread: threads (default: all cores).
      group: worlds per `mujoco.rollout` call.
    """

    def __init__(self, timing: Timing, options: model.PhysicsOptions | None = None,
                 nthread: int | None = None, group: int = 128):
        options = dataclasses.replace(options or model.PhysicsOptions(),
                                      timestep_s=timing.timestep_s)
        self.m = model.load(options)
        self.robot = model.robot_of(options)
        self.timing = timing
        self.slices = model.sensor_slices(self.m, self.robot)
        self.nthread = nthread or os.cpu_count() or 1
        self.group = group
        d = model.initial_data(self.m, self.robot)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state0 = np.empty(mujoco.mj_stateSize(self.m, spec))
        mujoco.mj_getState(self.m, d, self.state0, spec)
        self.targets = worlds_lib.Targets.of(self.m, self.robot.trunk_body)
        self._datas = [mujoco.MjData(self.m) for _ in range(self.nthread)]
        self._lock = threading.Lock()
        t = timing
        self.sample_index = t.num_pre - 1 + t.steps_per_sample * np.arange(t.num_samples + 1)

    def rollout(self, ctrl: np.ndarray, worlds: worlds_lib.Worlds | None = None) -> np.ndarray:
        """ctrl (N, num_steps, 8) radians -> sensor data (N, K + 1, nsensordata) float32.

        With `worlds` (K randomised worlds, `worlds.draw`): every target sequence in every
        world, one model per world (`worlds.mj_models`) in one flat batch of N x K rollouts;
        returns (N, K_worlds, K + 1, nsensordata).
        """
        ctrl = np.asarray(ctrl, dtype=np.float64)
        num = ctrl.shape[0]
        models, nw = [self.m], 1
        if worlds is not None:
            models = worlds_lib.mj_models(self.m, worlds, self.targets)
            nw = len(models)
            ctrl = np.repeat(ctrl, nw, axis=0)  # row n * K + k: genome n in world k
        total = ctrl.shape[0]
        out = np.empty((total, len(self.sample_index), self.m.nsensordata), np.float32)
        with self._lock, mujoco.rollout.Rollout(nthread=self.nthread) as runner:
            state, sensors = self._buffers(min(total, self.group), ctrl.shape[1])
            for a in range(0, total, self.group):
                b = min(total, a + self.group)
                m = self.m if worlds is None else [models[i % nw] for i in range(a, b)]
                runner.rollout(m, self._datas, np.tile(self.state0, (b - a, 1)), ctrl[a:b],
                               state=state[:b - a], sensordata=sensors[:b - a])
                out[a:b] = sensors[:b - a, self.sample_index]
        if worlds is None:
            return out
        return out.reshape((num, nw) + out.shape[1:])


    def _buffers(self, rows: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """`mujoco.rollout`'s per-step state and sensor outputs for `rows` rollouts, kept and
        reused from call to call (fresh ones cost page faults on a few hundred MB each call).
        Only the samples are read out of them."""
        shape = (rows, steps)
        if getattr(self, "_buf_shape", None) != shape:
            nstate = mujoco.mj_stateSize(self.m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            self._buf = (np.empty(shape + (nstate,)), np.empty(shape + (self.m.nsensordata,)))
            self._buf_shape = shape
        return self._buf


def rollout_callback(sim: MujocoSim, ctrl: jax.Array) -> jax.Array:
    """The MuJoCo C rollout as a traceable op: (N, num_steps, 8) -> (N, K + 1, nsensordata).

    Usable inside `jit` (and `lax.scan`): JAX calls back to the host with the batch's targets.
    """
    shape = jax.ShapeDtypeStruct(
        (ctrl.shape[0], sim.timing.num_samples + 1, sim.m.nsensordata), jnp.float32)
    return jax.pure_callback(sim.rollout, shape, ctrl, vmap_method="sequential")


def rollout_worlds_callback(sim: MujocoSim, ctrl: jax.Array,
                            worlds: worlds_lib.Worlds) -> jax.Array:
    """`MujocoSim.rollout` in K worlds as a traceable op: (N, num_steps, 8) and K worlds ->
    (N, K, K_samples + 1, nsensordata). The worlds' arrays go to the host with the targets."""
    nw = next(a.shape[0] for a in worlds if a is not None)
    shape = jax.ShapeDtypeStruct(
        (ctrl.shape[0], nw, sim.timing.num_samples + 1, sim.m.nsensordata), jnp.float32)
    return jax.pure_callback(sim.rollout, shape, ctrl, worlds, vmap_method="sequential")
