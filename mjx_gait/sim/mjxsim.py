"""The MJX backend (`physics.backend: mjx`): MJX's JAX engine, a `lax.scan` of `mjx.step`
vmapped over the batch; pure JAX, float32 (the GPU path). Same inputs and outputs as the other
backends (`mjx_gait.sim.physics`).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import io

import jax
import jax.numpy as jnp
import mujoco

from mjx_gait.sim import model, worlds as worlds_lib
from mjx_gait.sim.physics import Rollout, Timing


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
    robot: object  # the options' `sim.robot.Robot` (the closed loop's, loop/mjxloop.py)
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
                  timing=timing, targets=worlds_lib.Targets.of(m, robot.trunk_body),
                  robot=robot)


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


def rollout_of(timing, options, unroll: int) -> Rollout:
    """The MJX backend's rollout (`backends.REGISTRY`): its model and initial state traced."""
    sim = make_mjx(timing, options)

    def rollout(params, ctrl, w=None):
        if w is None:
            return rollout_batch(params, ctrl, timing, unroll)
        return rollout_worlds(params, ctrl, w, sim.targets, timing, unroll)

    return Rollout(rollout, sim.params, sim.slices)
