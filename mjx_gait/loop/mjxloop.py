"""The closed loop on MJX: one `lax.scan` over the samples, the physics substeps inside (one
compiled program, the GPU path); the MuJoCo C counterpart is `loop/chunked.py`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from mjx_gait.loop.closedloop import LoopOptions, Supervisor, bind_robot, plan_block, start
from mjx_gait.sim import mjxsim


def mjx_rollout(sim: mjxsim.MjxSim, supervisor: Supervisor, opts: LoopOptions, genomes, params):
    """Closed-loop MJX rollouts: one `lax.scan` over the samples, physics substeps inside.

    Args:
      sim: `mjxsim.make_mjx(timing, options)` (its timing is used).
      supervisor, opts: static (close over them, or jit with them static).
      genomes: (N, 7) the gait the robot starts with (the settle phase's).
      params: the supervisor's params, batched over N (leading axis N on every leaf).

    Returns:
      (sensordata (N, K + 1, nsensordata), log of (N, K, ...) arrays): the same samples as
      `mjxsim.rollout_batch`, ready for `objectives.compute`.
    """
    timing = sim.timing
    opts = bind_robot(opts, sim.robot)  # the sim's robot (its signs, servo, stand)
    pre, state0 = start(supervisor, opts, timing, genomes, params)
    mx, mx_fast, d0 = sim.params
    d = mjxsim.batched(d0, pre.shape[:1])
    fast_step, sensor_step = mjxsim.vmap_step(mx_fast), mjxsim.vmap_step(mx)

    def block(d, u_block):
        """(N, n, 8) targets: n - 1 steps of the sensor-less model, one with sensors."""
        d, _ = lax.scan(lambda d, u: (fast_step(d, u), None), d,
                        jnp.moveaxis(u_block[:, :-1], 1, 0))
        d = sensor_step(d, u_block[:, -1])
        return d, d.sensordata

    plan = jax.vmap(lambda p, st, row: plan_block(supervisor, opts, timing, p, st, row,
                                                  sim.slices))
    d, row0 = block(d, pre)

    def sample(carry, _):
        d, st, row = carry
        st, ctrl, log = plan(params, st, row)
        d, row = block(d, ctrl)
        return (d, st, row), (row, log)

    _, (rows, log) = lax.scan(sample, (d, state0, row0), None, length=timing.num_samples)
    rows = jnp.concatenate([row0[:, None], jnp.moveaxis(rows, 0, 1)], 1)
    return rows, jax.tree.map(lambda x: jnp.moveaxis(x, 0, 1), log)
