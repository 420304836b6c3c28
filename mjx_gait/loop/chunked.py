"""Closed-loop rollouts on MuJoCo C: `mujoco.rollout` one sample period at a time.

The CPG and the supervisor (`loop/closedloop.py`, jitted and vmapped over the robots) run on the
host between chunks: chunk c's controls come from the sensor data at its start, the physics of
every robot advances one sample period (`mujoco.rollout` from the state the last chunk ended
in), and its last row is the next sample. `mujoco.rollout` returns the state but not the
constraint solver's warm start (`qacc_warmstart`), which with 3 Newton iterations changes the
next step; each robot's chunk is therefore rolled out on its own `MjData` and its warm start
read back and passed to the next chunk (`initial_warmstart`), so the chunks join exactly: a
constant supervisor gives the open loop's samples bit for bit (tests/test_closedloop.py). The
robots are spread over `nthread` host threads (`mujoco.rollout` releases the GIL).
"""

from __future__ import annotations

import concurrent.futures
import functools
import os
import time

import jax
import jax.numpy as jnp
import mujoco
import mujoco.rollout
import numpy as np

from mjx_gait.sim import mujocosim, physics
from mjx_gait.loop import closedloop


class ChunkedSim:
    """MuJoCo C closed-loop rollouts for one timing and physics options.

    Args:
      timing: step counts (`physics.Timing`).
      options: physics overrides (`model.PhysicsOptions`).
      nthread: host threads (default: all cores).
    """

    def __init__(self, timing: physics.Timing, options=None, nthread: int | None = None):
        self.host = mujocosim.MujocoSim(timing, options, nthread=1)
        self.m, self.timing, self.slices = self.host.m, timing, self.host.slices
        self.robot = self.host.robot  # its fall rules and sensors: the options' robot
        self.nthread = nthread or os.cpu_count() or 1
        self._workers = [(mujoco.MjData(self.m), mujoco.rollout.Rollout(nthread=0))
                         for _ in range(self.nthread)]
        self._pool = concurrent.futures.ThreadPoolExecutor(self.nthread)
        self.physics_s = 0.0  # wall seconds inside mujoco.rollout in the last `rollout`

    @functools.lru_cache(maxsize=8)
    def _fns(self, supervisor, opts):
        t, slices = self.timing, self.slices
        start = jax.jit(lambda g, p: closedloop.start(supervisor, opts, t, g, p))
        plan = jax.jit(jax.vmap(
            lambda p, s, r: closedloop.plan_block(supervisor, opts, t, p, s, r, slices)))
        return start, plan

    def _advance(self, models, states, warm, ctrl, rows):
        """Steps every robot through ctrl (N, T, 8) from states (N, nstate) with warm starts
        (N, nv), in place; rows (N, nsensordata) gets each robot's last sensor row."""
        n, steps = ctrl.shape[:2]
        nstate = states.shape[1]
        bounds = np.linspace(0, n, self.nthread + 1).astype(int)

        def work(w):
            d, runner = self._workers[w]
            st = np.empty((1, steps, nstate))
            sd = np.empty((1, steps, self.m.nsensordata))
            for i in range(bounds[w], bounds[w + 1]):
                runner.rollout([models[i]], [d], states[i:i + 1], ctrl[i:i + 1],
                               initial_warmstart=warm[i:i + 1], state=st, sensordata=sd,
                               skip_checks=True, nstep=steps)
                states[i] = st[0, -1]
                warm[i] = d.qacc_warmstart
                rows[i] = sd[0, -1]

        list(self._pool.map(work, range(self.nthread)))

    def rollout(self, supervisor: closedloop.Supervisor, opts: closedloop.LoopOptions,
                genomes, params, models=None, keep_controls: bool = False):
        """Closed-loop rollouts of N robots.

        Args:
          supervisor, opts: the controller (hashable: a `Supervisor` of module functions and
            frozen `LoopOptions`); `opts.robot` None is this simulator's robot
            (`closedloop.bind_robot`), another robot is refused.
          genomes: (N, 7) the gait each robot starts with.
          params: the supervisor's params, leading axis N.
          models: None (the nominal model) or N `mujoco.MjModel`s, one per robot (randomised
            worlds, `worlds.mj_models`).
          keep_controls: also return the controls applied, (N, num_steps, 8) float64 radians
            (the settle phase, then each period's): `mujoco.rollout` of them from the initial
            state in one call replays the run exactly (every physics state; `loop/switchclip.py`).

        Returns:
          (sensordata (N, K + 1, nsensordata) float32, log of (N, K, ...) numpy arrays): the
          samples `mujocosim.MujocoSim.rollout` returns for the open loop; with keep_controls,
          (sensordata, log, controls).
        """
        start, plan = self._fns(supervisor, closedloop.bind_robot(opts, self.robot))
        t = self.timing
        genomes = jnp.asarray(genomes, jnp.float32)
        n = genomes.shape[0]
        models = [self.m] * n if models is None else list(models)
        if len(models) != n:
            raise ValueError(f"models: need one per robot ({n}), got {len(models)}")
        pre, state = start(genomes, params)
        states = np.tile(self.host.state0, (n, 1))
        warm = np.zeros((n, self.m.nv))
        rows = np.empty((n, self.m.nsensordata))
        out = np.empty((n, t.num_samples + 1, self.m.nsensordata), np.float32)
        self.physics_s = 0.0
        ctrl = np.ascontiguousarray(pre, np.float64)
        logs, kept = [], []
        for k in range(t.num_samples + 1):
            t0 = time.perf_counter()
            self._advance(models, states, warm, ctrl, rows)
            self.physics_s += time.perf_counter() - t0
            if keep_controls:
                kept.append(ctrl)
            out[:, k] = rows
            if k == t.num_samples:
                break
            state, c, log = plan(params, state, jnp.asarray(out[:, k]))
            ctrl = np.ascontiguousarray(c, np.float64)
            logs.append(log)
        log = jax.tree.map(lambda *a: np.stack([np.asarray(x) for x in a], 1), *logs)
        if keep_controls:
            return out, log, np.concatenate(kept, axis=1)
        return out, log
