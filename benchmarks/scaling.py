"""Scaling: seconds per GA generation vs seeds S (batch S x 19 x 30), and vs device count.

    python benchmarks/scaling.py [--seeds 1 4 16] [--seconds 1] [--backend auto]
                                 [--devices 1 2] [--json FILE] [--no-csv]

Each measurement runs in a fresh process (the device count is fixed when JAX starts; on a CPU
`--devices K` fakes K devices with XLA_FLAGS=--xla_force_host_platform_device_count=K). A
generation is the full jitted step: ask for all S x 19 GAs, one flat physics batch, Tchebycheff,
tell. Reported: compile (first step minus a warm one), the warm step, gaits/s and physics
steps/s. With several devices the backend is MJX (the MuJoCo C backend runs on the host and is
not sharded). Appends rows to benchmarks/results.csv (backend "ga-generation").
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from throughput import _cpu_model, append_results  # noqa: E402


def measure(seeds: int, seconds: float, backend: str, repeats: int, population: int = 30) -> dict:
    import jax

    from mjx_gait import config as config_lib
    from mjx_gait.sim import backends
    from mjx_gait.opt import optimizer
    from mjx_gait.sim import parallel
    from mjx_gait.evaluate import make_evaluate_fn, make_timing

    cfg = config_lib.apply_overrides({}, [f"seeds={seeds}", f"eval.seconds={seconds}",
                                          f"physics.backend={backend}",
                                          f"ga.population={population}",
                                          f"ga.elite={min(3, population - 1)}"])
    backend = backends.resolve_backend(backend)
    timing = make_timing(seconds)
    fn, params = make_evaluate_fn(timing, backend)
    params = parallel.replicate(params)
    step = jax.jit(optimizer.make_generation_step(cfg, fn, shard=backend == "mjx"),
                   out_shardings=parallel.replicated_sharding())
    carry = optimizer.init_carry(cfg)
    t = time.perf_counter()
    carry, _ = step(params, carry, optimizer.generation_key(cfg, 0))
    jax.block_until_ready(carry)
    first = time.perf_counter() - t
    times = []
    for g in range(repeats):
        t = time.perf_counter()
        carry, _ = step(params, carry, optimizer.generation_key(cfg, 1 + g))
        jax.block_until_ready(carry)
        times.append(time.perf_counter() - t)
    gen_s = min(times)
    n = seeds * 19 * cfg.ga.population
    return {"seeds": seeds, "n": n, "devices": jax.device_count(), "backend": backend,
            "device": f"{jax.default_backend()}:{jax.devices()[0].device_kind}",
            "seconds": seconds, "generation_s": round(gen_s, 3),
            "compile_s": round(max(first - gen_s, 0.0), 2),
            "evals_per_s": round(n / gen_s, 1),
            "steps_per_s": round(n * timing.num_steps / gen_s, 1)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument("--seconds", type=float, default=1.0, help="measured gait seconds")
    p.add_argument("--backend", default="auto", choices=["auto", "mjx", "mujoco"])
    p.add_argument("--devices", type=int, nargs="+", default=[1],
                   help="fake CPU device counts to compare (MJX backend)")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--population", type=int, default=30, help="per weight vector (paper: 30)")
    p.add_argument("--timeout", type=float, default=900, help="seconds per measurement")
    p.add_argument("--json")
    p.add_argument("--no-csv", action="store_true")
    p.add_argument("--child", nargs=2, type=int, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.child[0], args.seconds, args.backend, args.repeats,
                                 args.population)))
        return 0
    rows = []
    for k in args.devices:
        for s in args.seeds:
            env = dict(os.environ)
            backend = args.backend
            if k > 1:
                env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") +
                                    f" --xla_force_host_platform_device_count={k}").strip()
                backend = "mjx"
            cmd = [sys.executable, __file__, "--child", str(s), str(k), "--seconds",
                   str(args.seconds), "--backend", backend, "--repeats", str(args.repeats),
                   "--population", str(args.population)]
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, env=env,
                                     timeout=args.timeout)
            except subprocess.TimeoutExpired:
                print(f"S={s} devices={k}: no result in {args.timeout} s", file=sys.stderr)
                continue
            if out.returncode != 0:
                print(f"S={s} devices={k}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
                continue
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(f"  S={s:3d} N={row['n']:6d} devices={row['devices']} {row['backend']}: "
                  f"{row['generation_s']:.2f} s/generation, compile {row['compile_s']:.1f} s",
                  file=sys.stderr, flush=True)
    lines = [f"GA generation time, {args.seconds:g} s gaits (+0.75 s settle), "
             f"{rows[0]['device'] if rows else '?'}", "",
             "| seeds | gaits | devices | backend | s / generation | gaits/s | steps/s | compile s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['seeds']} | {r['n']} | {r['devices']} | {r['backend']} | "
                     f"{r['generation_s']:.2f} | {r['evals_per_s']:.0f} | "
                     f"{r['steps_per_s']:,.0f} | {r['compile_s']:.1f} |")
    print("\n".join(lines))
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows}, indent=2) + "\n")
    if not args.no_csv and rows:
        append_results([[_cpu_model(), os.cpu_count(), f"{r['device']}x{r['devices']}",
                         f"ga-generation-{r['backend']}-S{r['seeds']}", r["n"], r["seconds"],
                         "", r["steps_per_s"], r["evals_per_s"], r["compile_s"], "", ""]
                        for r in rows])
    return 0


if __name__ == "__main__":
    sys.exit(main())
