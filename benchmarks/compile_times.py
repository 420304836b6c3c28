"""Compile times on this machine (docs/design.md#compile-time): a GA generation step at XLA's
default LLVM optimisation level (3) and at 3, 2 and 1, with a fake physics like
tests/test_algorithms.py's (are the results bitwise the default's?), and the MuJoCo C
evaluation's two cacheable stages (targets, measures) against the fused program with its host
callback.

    python benchmarks/compile_times.py [--json FILE]

Prints CPU-seconds per compile; run it on an otherwise idle machine. Not a test: a speed
claim is a measured ratio, kept here.
"""

from __future__ import annotations

import argparse
import json
import time

import mjx_gait  # noqa: F401  (the package's XLA flag before JAX starts)
import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import config as config_lib
from mjx_gait.evaluate import make_evaluate_fn, make_timing
from mjx_gait.opt import optimizer
from mjx_gait.sim import genome


def _fake_evaluate(params, genomes):
    from mjx_gait.evaluate import EvalResult
    from collections import namedtuple

    u = (genomes - genome.LOWER) / (genome.UPPER - genome.LOWER)
    obj = jnp.stack([0.2 + u[:, 6], params * u[:, 0] * u[:, 6], 60.0 * (1.0 - u[:, 0])], 1)
    return EvalResult(obj, namedtuple("D", "fallen")(genomes[:, 1] > 50))


def _cpu(fn):
    t = time.process_time()
    out = fn()
    return out, time.process_time() - t


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", help="also write the numbers to this file")
    args = p.parse_args(argv)
    res = {}
    cfg = config_lib.apply_overrides({}, ["ga.population=6", "ga.elite=2", "seeds=2",
                                          "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1],[0.4,0.3,0.3]]"])
    step = optimizer.make_generation_step(cfg, _fake_evaluate, shard=False)
    a = (jnp.float32(100.0), optimizer.init_carry(cfg), optimizer.generation_key(cfg, 0))
    outs = {}
    for level in (None, 3, 2, 1):  # None: XLA's default (XLA_FLAGS, else XLA's own)
        opts = None if level is None else {"xla_backend_optimization_level": level}
        compiled, s = _cpu(lambda: jax.jit(step).trace(*a).lower().compile(opts))
        outs[level] = jax.tree.leaves(compiled(*a))
        res[f"ga_step_level_{level or 'default'}_cpu_s"] = round(s, 2)
    for level in (3, 2, 1):
        res[f"ga_step_level_{level}_bitwise_equal_default"] = all(
            np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)
            for x, y in zip(outs[None], outs[level]))
    fn, params = make_evaluate_fn(make_timing(0.3), "mujoco")
    x = jnp.asarray(np.asarray(genome.random_feasible(jax.random.key(0), 64)))
    _, res["c_fused_cpu_s"] = _cpu(lambda: jax.jit(fn).trace(params, x).lower().compile())
    prep, fin = fn.host_stages.prepare, fn.host_stages.finish
    ctrl, res["c_prepare_cpu_s"] = _cpu(lambda: jax.jit(prep).trace(params, x).lower()
                                        .compile())
    sensors = fn.host_stages.rollout(np.asarray(ctrl(params, x)))
    _, res["c_finish_cpu_s"] = _cpu(lambda: jax.jit(fin).trace(sensors).lower().compile())
    res = {k: (round(v, 2) if isinstance(v, float) else v) for k, v in res.items()}
    print(json.dumps(res, indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
