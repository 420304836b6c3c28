"""The paper sweep's generation on a CPU against the raw `mujoco.rollout` floor, in one run.

    python benchmarks/cpu_floor.py [--seconds 12] [--generations 2] [--json FILE]

Measures, in one process on this machine (the paper's shape: 19 weight vectors x 30 = 570 gaits,
MuJoCo C backend, all cores):
  floor       `mujoco.rollout` of the generation's 570 target sequences (float64, precomputed,
              all cores, one call, no JAX): the physics alone
  physics     the backend's host rollout inside a generation (`MujocoSim.rollout`)
  generation  one full generation step (GA ask, CPG targets, physics, objectives, tell)
and prints generation / floor and where the rest goes (targets + transfer, the host rollout's
own overhead over the floor, objectives + GA).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--generations", type=int, default=2, help="timed generations (after one warm)")
    p.add_argument("--json")
    args = p.parse_args(argv)

    import jax
    import mujoco
    import mujoco.rollout
    import numpy as np

    from mjx_gait import config as config_lib
    from mjx_gait.opt import optimizer
    from mjx_gait.sim import mujocosim
    from mjx_gait.evaluate import make_evaluate_fn, make_timing
    from throughput import _cpu_model  # benchmarks/ (this script's folder)

    cfg = config_lib.apply_overrides({}, [f"eval.seconds={args.seconds}",
                                          "physics.backend=mujoco"])
    options = cfg.physics_options()
    timing = make_timing(cfg.eval.seconds, options)
    host_s, host_cpu, ctrl_seen = [], [], []
    inner = mujocosim.MujocoSim.rollout

    def timed(self, ctrl, worlds=None):
        t, c = time.perf_counter(), time.process_time()
        out = inner(self, ctrl, worlds)
        host_s.append(time.perf_counter() - t)
        host_cpu.append(time.process_time() - c)
        ctrl_seen.append(np.asarray(ctrl))
        return out

    mujocosim.MujocoSim.rollout = timed
    fn, params = make_evaluate_fn(timing, "mujoco", options, eval_options=cfg.eval_options())
    step = jax.jit(optimizer.make_generation_step(cfg, fn, shard=False))
    carry = optimizer.init_carry(cfg)
    carry, _ = step(params, carry, optimizer.generation_key(cfg, 0))  # compile + generation 0
    jax.block_until_ready(carry)
    gen_s, gen_cpu = [], []
    host_s.clear()
    host_cpu.clear()
    for g in range(1, args.generations + 1):
        t, c = time.perf_counter(), time.process_time()
        carry, _ = step(params, carry, optimizer.generation_key(cfg, g))
        jax.block_until_ready(carry)
        gen_s.append(time.perf_counter() - t)
        gen_cpu.append(time.process_time() - c)

    # the floor: the last generation's targets, one mujoco.rollout call, nothing else
    sim = mujocosim.MujocoSim(timing, options)
    ctrl = np.asarray(ctrl_seen[-1], np.float64)
    n = ctrl.shape[0]
    datas = [mujoco.MjData(sim.m) for _ in range(sim.nthread)]
    state0 = np.tile(sim.state0, (n, 1))
    floor_s, floor_cpu = [], []
    with mujoco.rollout.Rollout(nthread=sim.nthread) as runner:
        for _ in range(2):
            t, c = time.perf_counter(), time.process_time()
            for a in range(0, n, sim.group):
                runner.rollout(sim.m, datas, state0[a:a + sim.group], ctrl[a:a + sim.group])
            floor_s.append(time.perf_counter() - t)
            floor_cpu.append(time.process_time() - c)
    direct_s, direct_cpu = [], []  # the backend's host rollout, outside the compiled step
    for _ in range(2):
        t, c = time.perf_counter(), time.process_time()
        inner(sim, ctrl)
        direct_s.append(time.perf_counter() - t)
        direct_cpu.append(time.process_time() - c)
    res = {"cpu": _cpu_model(), "cores": os.cpu_count(), "n": n, "seconds": args.seconds,
           "steps_per_eval": timing.num_steps, "generation_s": min(gen_s),
           "host_rollout_s": min(host_s[-args.generations:]), "floor_s": min(floor_s),
           "host_rollout_direct_s": min(direct_s),
           # CPU seconds (all threads of this process): what the work costs, whatever else
           # runs on the machine
           "generation_cpu_s": min(gen_cpu), "host_rollout_cpu_s": min(host_cpu[-args.generations:]),
           "floor_cpu_s": min(floor_cpu), "host_rollout_direct_cpu_s": min(direct_cpu)}
    res["cpu_ratio"] = res["generation_cpu_s"] / res["floor_cpu_s"]
    res["ratio"] = res["generation_s"] / res["floor_s"]
    res["outside_host_rollout_s"] = res["generation_s"] - res["host_rollout_s"]
    res["host_over_floor_s"] = res["host_rollout_s"] - res["floor_s"]
    print(f"{res['cpu']}, {res['cores']} cores: {n} gaits of {args.seconds:g} s "
          f"({timing.num_steps} steps each)")
    print(f"  generation {res['generation_s']:.2f} s, host rollout {res['host_rollout_s']:.2f} s, "
          f"floor {res['floor_s']:.2f} s ({n * timing.num_steps / res['floor_s']:,.0f} steps/s)")
    print(f"  generation / floor = {res['ratio']:.3f}; outside the host rollout (targets, "
          f"transfer, objectives, GA) {res['outside_host_rollout_s']:.2f} s; host rollout over "
          f"the floor (sample gather, float casts) {res['host_over_floor_s']:.2f} s; the same "
          f"host rollout called directly {res['host_rollout_direct_s']:.2f} s")
    print(f"  CPU seconds: generation {res['generation_cpu_s']:.2f}, host rollout "
          f"{res['host_rollout_cpu_s']:.2f}, direct {res['host_rollout_direct_cpu_s']:.2f}, floor "
          f"{res['floor_cpu_s']:.2f}: generation / floor = {res['cpu_ratio']:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
