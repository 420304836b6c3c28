"""The smoke step before any Warp timing (benchmarks/gpu.sh): MuJoCo Warp against MuJoCo C.

    python benchmarks/warp_smoke.py [--n 8] [--seconds 2.76] [--json FILE]

Scores N random feasible genomes with `physics.backend: warp` (natively, `sim/warpsim.py`) and
with MuJoCo C, and exits 1 (refusing the timings after it) if any world that moves in C is
motionless in Warp (the bug of MJX's batching glue on a GPU), or any world's velocity differs
from C's by more than max(5 mm/s, 15 %) (tests/test_evaluate.py's per-genome tolerance). Then
the same batch twice in Warp: whether a rerun is bitwise the same (contact order on a GPU).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import jax
import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=8)
    p.add_argument("--seconds", type=float, default=2.76)
    p.add_argument("--json")
    p.add_argument("--figures", type=int, nargs="*", default=[],
                   help="after the smoke: time 12 s gaits at these batch sizes (one process)")
    p.add_argument("--figure-seconds", type=float, default=12.0)
    args = p.parse_args(argv)
    from mjx_gait.evaluate import Evaluator
    from mjx_gait.sim import genome

    x = genome.random_feasible(jax.random.key(0), args.n)
    t = time.perf_counter()
    warp = Evaluator(args.seconds, backend="warp")
    a = warp(x)
    first_s = time.perf_counter() - t
    t = time.perf_counter()
    a2 = warp(x)
    warm_s = time.perf_counter() - t
    c = Evaluator(args.seconds, backend="mujoco")(x)
    vw, vc = np.asarray(a.details.velocity), np.asarray(c.details.velocity)
    dw = vw * args.seconds  # mm of forward travel
    dc = vc * args.seconds
    motionless = (np.abs(vc) > 5.0) & (np.abs(vw) < 1.0)
    off = np.abs(vw - vc) > np.maximum(5.0, 0.15 * np.abs(vc))
    same = bool(np.array_equal(np.asarray(a.objectives), np.asarray(a2.objectives)))
    rerun = np.max(np.abs(np.asarray(a.objectives) - np.asarray(a2.objectives)), axis=0)
    from mjx_gait.sim import model

    det = Evaluator(args.seconds, backend="warp",
                    options=model.PhysicsOptions(warp_deterministic=True))
    d1 = det(x)
    t = time.perf_counter()
    d2 = det(x)
    det_s = time.perf_counter() - t
    res = {"device": str(jax.devices()[0]), "n": args.n, "seconds": args.seconds,
           "travel_mm_warp": np.round(dw, 1).tolist(), "travel_mm_c": np.round(dc, 1).tolist(),
           "motionless": int(motionless.sum()), "beyond_tolerance": int(off.sum()),
           "rerun_bitwise_equal": same, "rerun_max_abs_diff": rerun.tolist(),
           "first_call_s": first_s, "warm_call_s": warm_s,
           "deterministic_rerun_bitwise_equal": bool(np.array_equal(
               np.asarray(d1.objectives), np.asarray(d2.objectives))),
           "deterministic_warm_call_s": det_s}
    ok = not (motionless.any() or off.any())
    if not ok:
        print(f"SMOKE FAILED: {int(motionless.sum())} motionless, {int(off.sum())} beyond the "
              "tolerance: no timing", file=sys.stderr)
    else:
        print("smoke passed: every world moves as in MuJoCo C", file=sys.stderr, flush=True)
        res["figures"] = [_figure(n, args.figure_seconds) for n in args.figures]
    print(json.dumps(res, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=1)
    return 0 if ok else 1


def _figure(n: int, seconds: float) -> dict:
    """One evaluation of `n` random feasible gaits of `seconds` (CPG, MuJoCo Warp, objectives):
    the first call (JAX compile, graph capture) and a warm one, in physics steps per second."""
    from mjx_gait.evaluate import Evaluator
    from mjx_gait.sim import genome

    x = genome.random_feasible(jax.random.key(1), n)
    t = time.perf_counter()
    ev = Evaluator(seconds, backend="warp")
    np.asarray(ev(x).objectives)
    first = time.perf_counter() - t
    t = time.perf_counter()
    obj = np.asarray(ev(x).objectives)
    warm = time.perf_counter() - t
    steps = ev.timing.num_steps
    row = {"n": n, "seconds": seconds, "steps": steps, "first_call_s": first, "warm_s": warm,
           "ms_per_batched_step": 1e3 * warm / steps, "steps_per_s": n * steps / warm,
           "finite": bool(np.isfinite(obj).all())}
    print(json.dumps(row), file=sys.stderr, flush=True)
    return row


if __name__ == "__main__":
    sys.exit(main())
