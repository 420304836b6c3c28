"""MJX closed loop (`closedloop.mjx_rollout`, one scan over the samples) against the MJX open
loop (`physics.rollout_batch` of `physics.controls`) under a constant supervisor.

    python benchmarks/closedloop_mjx_check.py [--seconds 0.3] [--genome 45,40,50,5,-5,15,11]

Prints the compile+run time of each, the largest difference of every sensor field and the
three objectives of both. On a 2-core CPU each compile takes minutes (the GPU path); the
settle phase is shortened (0.1 s ramp, 0.02 s hold) to keep the program small.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import evaluate as ev
from mjx_gait.sim import closedloop, genome as genome_lib, model, objectives, physics
from mjx_gait.sim import supervisors as sv


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=0.3)
    p.add_argument("--genome", default="45,40,50,5,-5,15,11")
    args = p.parse_args()
    t = ev.make_timing(args.seconds, ramp_s=0.1, hold_s=0.02)
    g = genome_lib.parse_genome(args.genome)[None]
    sim = physics.make_mjx(t)
    t0 = time.perf_counter()
    f_open = jax.jit(lambda prm, g: physics.rollout_batch(
        prm, physics.controls(g, t, servo="webots"), t))
    ref = np.asarray(f_open(sim.params, g))
    print(f"open loop: compile + run {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    f_closed = jax.jit(lambda g, prm: closedloop.mjx_rollout(
        sim, sv.CONSTANT, closedloop.LoopOptions(), g, prm))
    out = np.asarray(f_closed(g, sv.constant_params(g))[0])
    print(f"closed loop: compile + run {time.perf_counter() - t0:.1f} s")
    print(f"samples {out.shape}, identical: {np.array_equal(out, ref)}")
    for k, (a, b) in sim.slices.items():
        print(f"  {k:14s} max |diff| {np.abs(out[..., a:b] - ref[..., a:b]).max():.3g}"
              f"  (max |value| {np.abs(ref[..., a:b]).max():.3g})")
    for name, s in (("open", ref), ("closed", out)):
        m = objectives.compute(model.split_sensordata(jnp.asarray(s), sim.slices),
                               t.sample_period_s)
        print(f"  {name:6s} vibration, velocity, wsm: {np.asarray(m.stacked())[0]}")


if __name__ == "__main__":
    main()
