"""Throughput: the MJX and MuJoCo C backends through `evaluate`, against plain `mujoco.rollout`.

    python benchmarks/throughput.py [--n 30 570 2280] [--seconds 2] [--backends mjx mujoco baseline]
                                    [--robot ers7 go1lite] [--json FILE] [--no-csv]

Rows (each measured in a fresh subprocess, so peak memory is the row's own):
  mjx       `Evaluator(backend="mjx")`: CPG + vmapped MJX scan + objectives, one jitted call.
  warp      `Evaluator(backend="warp")`: MuJoCo Warp natively (sim/warpsim.py; needs warp-lang).
  mujoco    `Evaluator(backend="mujoco")`: the same, physics by MuJoCo C between two jitted
            stages (`parallel.jit_evaluate`; rows before 2026-12-17 12:50 UTC: one jitted call
            with a host callback, the same numbers).
  baseline  what a user would write by hand: `mujoco.rollout` on the same model with the same
            precomputed controls, all cores, no JAX — the floor on this machine.
Physics steps count every step of an evaluation (0.75 s settle + the measured gait). Compile
time (first call minus a warm call) is reported apart. For `mujoco` the share of the call spent
outside the physics (CPG, objectives, transfers) is measured by timing the host rollout inside
the callback; `--generation` also times one full GA generation step at the largest N.

`--robot` (names or robot.yaml paths, default ers7) measures each row on each robot (random
feasible genomes of that robot's genome space); a row of another robot than the ERS-7 is
labelled `backend[robot=NAME]`.

Prints a table with the ratios a/c (mjx/baseline) and b/c (mujoco/baseline), writes `--json`,
and appends one line per row to benchmarks/results.csv with the machine.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _cpu_model() -> str:
    from mjx_gait.sim import checks  # light: no JAX
    return checks.machine()["cpu"]


CSV_HEADER = ["date", "cpu", "cores", "device", "backend", "n", "seconds", "timestep_s",
              "steps_per_s", "evals_per_s", "compile_s", "ratio_vs_baseline", "peak_rss_mb"]


def append_results(rows: list[list]) -> None:
    """Appends rows (CSV_HEADER order, without the date) to benchmarks/results.csv."""
    path = HERE / "results.csv"
    new = not path.exists()
    stamp = datetime.datetime.now().isoformat(timespec="seconds")
    with open(path, "a", newline="") as fh:
        w = csv.writer(fh)
        if new:
            w.writerow(CSV_HEADER)
        for r in rows:
            w.writerow([stamp, *r])


def _genomes(n: int, robot: str = "ers7"):
    import jax

    from mjx_gait.sim import genome, robot as robot_lib
    if robot == "ers7":
        return genome.random_feasible(jax.random.key(0), n)
    return genome.space(robot_lib.get(robot).genome).random_feasible(jax.random.key(0), n)


def _peak_device_mb() -> float | None:
    """Peak accelerator memory in use (MB) of this process, or None on a CPU / unknown."""
    import jax
    stats = jax.devices()[0].memory_stats() if jax.default_backend() != "cpu" else None
    if not stats or "peak_bytes_in_use" not in stats:
        return None
    return round(stats["peak_bytes_in_use"] / 2**20, 1)


def measure_row(backend: str, n: int, seconds: float, repeats: int, unroll: int = 1,
                iterations: int | None = None, ls_iterations: int | None = None,
                contact_buffer: float = 1.0, warp_graph: str | None = None,
                robot: str = "ers7") -> dict:
    import jax
    import numpy as np

    from mjx_gait.sim import model, mujocosim, physics
    from mjx_gait.evaluate import Evaluator, make_timing

    x = _genomes(n, robot)
    options = model.PhysicsOptions(iterations=iterations, ls_iterations=ls_iterations,
                                   contact_buffer=contact_buffer, warp_graph=warp_graph,
                                   robot=robot)
    timing = make_timing(seconds, options)
    m0 = model.load(options)
    row = {"backend": backend, "n": n, "seconds": seconds, "timestep_s": timing.timestep_s,
           "steps_per_eval": timing.num_steps, "unroll": unroll,
           "iterations": int(m0.opt.iterations), "ls_iterations": int(m0.opt.ls_iterations),
           "contact_buffer": contact_buffer, "warp_graph": warp_graph, "robot": robot,
           "iterations_set": iterations is not None or ls_iterations is not None}
    if backend == "baseline":
        import mujoco
        import mujoco.rollout

        from mjx_gait.sim import model
        spec = model.robot_of(options)
        ctrl = np.asarray(physics.controls(x, timing, robot=spec), np.float64)
        m = model.load(dataclasses.replace(options, timestep_s=timing.timestep_s))
        d = mujoco.MjData(m)
        d.qpos[:] = model.initial_qpos(m, robot=spec)
        mujoco.mj_forward(m, d)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        s0 = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, s0, spec)
        nthread = os.cpu_count()
        datas = [mujoco.MjData(m) for _ in range(nthread)]
        t0 = time.perf_counter()
        with mujoco.rollout.Rollout(nthread=nthread) as r:
            first = time.perf_counter() - t0
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                for a in range(0, n, 128):  # same grouping as the backend: bounded memory
                    r.rollout(m, datas, np.tile(s0, (min(n, a + 128) - a, 1)), ctrl[a:a + 128])
                times.append(time.perf_counter() - t)
        run_s = min(times)
        row["compile_s"] = round(first, 3)
    else:
        ev = Evaluator(seconds, backend=backend, options=options, unroll=unroll)
        host_time = []
        if backend == "mujoco":
            inner = mujocosim.MujocoSim.rollout

            def timed(self, ctrl):
                t = time.perf_counter()
                out = inner(self, ctrl)
                host_time.append(time.perf_counter() - t)
                return out
            mujocosim.MujocoSim.rollout = timed
        t = time.perf_counter()
        jax.block_until_ready(ev(x))
        first = time.perf_counter() - t
        times = []
        host_time.clear()
        for _ in range(repeats):
            t = time.perf_counter()
            jax.block_until_ready(ev(x))
            times.append(time.perf_counter() - t)
        run_s = min(times)
        row["compile_s"] = round(max(first - run_s, 0.0), 3)
        if host_time:
            row["outside_physics_share"] = round(1.0 - min(host_time) / run_s, 4)
    row["run_s"] = round(run_s, 4)
    row["evals_per_s"] = round(n / run_s, 2)
    row["steps_per_s"] = round(n * timing.num_steps / run_s, 1)
    row["ms_per_batched_step"] = round(run_s / timing.num_steps * 1e3, 4)
    row["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    row["peak_device_mb"] = _peak_device_mb()
    return row


def measure_generation(seconds: float) -> dict:
    """One GA generation of the paper's shape (19 weights x 30) on the auto backend."""
    import jax

    from mjx_gait import config as config_lib
    from mjx_gait.opt import optimizer
    from mjx_gait.evaluate import make_evaluate_fn, make_timing

    cfg = config_lib.apply_overrides({}, [f"eval.seconds={seconds}"])
    timing = make_timing(seconds)
    fn, params = make_evaluate_fn(timing, cfg.physics.backend)
    step = jax.jit(optimizer.make_generation_step(cfg, fn))
    carry = optimizer.init_carry(cfg)
    carry, _ = step(params, carry, optimizer.generation_key(cfg, 0))
    jax.block_until_ready(carry)
    t = time.perf_counter()
    carry, _ = step(params, carry, optimizer.generation_key(cfg, 1))
    jax.block_until_ready(carry)
    gen_s = time.perf_counter() - t
    x = _genomes(570)
    from mjx_gait.evaluate import Evaluator
    ev = Evaluator(seconds, backend=cfg.physics.backend)
    jax.block_until_ready(ev(x))
    t = time.perf_counter()
    jax.block_until_ready(ev(x))
    eval_s = time.perf_counter() - t
    return {"generation_s": round(gen_s, 3), "evaluate_s": round(eval_s, 3),
            "ga_share": round(max(gen_s - eval_s, 0.0) / gen_s, 4)}


def label(r: dict) -> str:
    """The row's backend with its non-default levers, e.g. `warp[graph=jax,buffer=0.5]`."""
    levers = [f"{k}={r[k]}" for k, default in (("robot", "ers7"), ("unroll", 1),
                                               ("contact_buffer", 1.0), ("warp_graph", None))
              if r.get(k, default) != default]
    if r.get("iterations_set"):
        levers.append(f"iterations={r['iterations']}/{r['ls_iterations']}")
    return r["backend"] + (f"[{','.join(levers)}]" if levers else "")


def _machine() -> dict:
    import jax
    return {"cpu": _cpu_model(), "cores": os.cpu_count(), "device": _device_kind(),
            "jax": jax.__version__}


def append_json(path: str) -> None:
    """Appends the rows of a `--json` file (measured elsewhere, e.g. on a GPU machine) to
    benchmarks/results.csv with that machine's names."""
    data = json.loads(Path(path).read_text())
    m = data["machine"]
    base = {(r.get("robot", "ers7"), r["n"]): r["steps_per_s"] for r in data["rows"]
            if r["backend"] == "baseline"}
    append_results([[m["cpu"], m["cores"], m["device"], label(r), r["n"], r["seconds"],
                     r["timestep_s"], r["steps_per_s"], r["evals_per_s"], r["compile_s"],
                     round(r["steps_per_s"] / base[_key(r)], 3) if _key(r) in base else "",
                     r["peak_rss_mb"]] for r in data["rows"]])


def _key(r: dict) -> tuple:
    return (r.get("robot", "ers7"), r["n"])


def _device_kind() -> str:
    import jax
    return f"{jax.default_backend()}:{jax.devices()[0].device_kind}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Throughput of the physics backends vs mujoco.rollout")
    p.add_argument("--n", type=int, nargs="+", default=[30, 570, 2280])
    p.add_argument("--seconds", type=float, default=2.0,
                   help="measured gait seconds per evaluation (plus the 0.75 s settle)")
    p.add_argument("--backends", nargs="+", default=["mjx", "mujoco", "baseline"],
                   choices=["mjx", "warp", "mujoco", "baseline"])
    p.add_argument("--robot", nargs="+", default=["ers7"],
                   help="robots (shipped names or robot.yaml paths), each measured in turn")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--unroll", type=int, default=1, help="MJX inner-scan unroll")
    p.add_argument("--iterations", type=int, help="solver iterations (default: the model's)")
    p.add_argument("--ls-iterations", type=int, help="line-search iterations (default: model's)")
    p.add_argument("--contact-buffer", type=float, default=1.0,
                   help="warp: contact/constraint buffers as a multiple of the model's need")
    p.add_argument("--warp-graph", choices=["graph", "none"],
                   help="warp: CUDA graph mode (default: MJX's)")
    p.add_argument("--json", help="write {'rows': [...]} here")
    p.add_argument("--no-csv", action="store_true", help="do not append to benchmarks/results.csv")
    p.add_argument("--generation", action="store_true",
                   help="also time one GA generation (19 x 30) against evaluate alone")
    p.add_argument("--append-json", metavar="FILE",
                   help="only append FILE's rows (a --json of another machine) to results.csv")
    p.add_argument("--row", nargs=2, metavar=("BACKEND", "N"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.append_json:
        append_json(args.append_json)
        return 0

    if args.row:  # child process: one measurement, JSON on stdout
        print(json.dumps(measure_row(args.row[0], int(args.row[1]), args.seconds, args.repeats,
                                     args.unroll, args.iterations, args.ls_iterations,
                                     args.contact_buffer, args.warp_graph, args.robot[0])))
        return 0

    rows = []
    for robot, n, backend in ((r, n, b) for r in args.robot for n in args.n
                              for b in args.backends):
        cmd = [sys.executable, __file__, "--row", backend, str(n), "--seconds",
               str(args.seconds), "--repeats", str(args.repeats), "--unroll", str(args.unroll),
               "--robot", robot]
        for flag, val in (("--iterations", args.iterations),
                          ("--ls-iterations", args.ls_iterations),
                          ("--contact-buffer", args.contact_buffer),
                          ("--warp-graph", args.warp_graph)):
            if val is not None:
                cmd += [flag, str(val)]
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"{backend} n={n}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
            continue
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        if args.json:  # written as they come: a run cut short keeps its finished rows
            Path(args.json).write_text(json.dumps({"machine": _machine(), "rows": rows,
                                                   "generation": None}, indent=2) + "\n")
        print(f"  {label(row):8s} n={n:5d}: {row['steps_per_s']:>11,.0f} steps/s "
              f"{row['ms_per_batched_step']:.3f} ms/step "
              f"{row['evals_per_s']:8.2f} evals/s  compile {row['compile_s']:.1f} s  "
              f"peak {row['peak_rss_mb']:.0f} MB host, {row['peak_device_mb']} MB device",
              file=sys.stderr, flush=True)
    gen = measure_generation(args.seconds) if args.generation else None

    machine = _machine()
    base = {_key(r): r["steps_per_s"] for r in rows if r["backend"] == "baseline"}
    hdr = (f"Throughput, {args.seconds:g} s gaits (+0.75 s settle) at dt "
           f"{rows[0]['timestep_s'] * 1e3:g} ms; {machine['cpu']}, {machine['cores']} cores, "
           f"{machine['device']}")
    lines = [hdr, "", "| backend | N | steps/s | ms/batched step | evals/s | vs baseline | "
             "compile s | outside physics | peak host MB | peak device MB |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = r["steps_per_s"] / base[_key(r)] if _key(r) in base else float("nan")
        r["ratio_vs_baseline"] = round(ratio, 3)
        share = r.get("outside_physics_share")
        lines.append(f"| {label(r)} | {r['n']} | {r['steps_per_s']:,.0f} | "
                     f"{r['ms_per_batched_step']:.3f} | "
                     f"{r['evals_per_s']:.2f} | {ratio:.2f} | {r['compile_s']:.1f} | "
                     f"{'' if share is None else f'{share:.1%}'} | {r['peak_rss_mb']:.0f} | "
                     f"{r['peak_device_mb'] or ''} |")
    if gen:
        lines += ["", f"One GA generation (19 x 30 = 570 gaits): {gen['generation_s']:.2f} s, "
                  f"evaluate alone {gen['evaluate_s']:.2f} s: GA + scalarisation share "
                  f"{gen['ga_share']:.1%}"]
    print("\n".join(lines))
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine, "rows": rows,
                                               "generation": gen}, indent=2) + "\n")
    if not args.no_csv:
        append_results([[machine["cpu"], machine["cores"], machine["device"], label(r),
                         r["n"], r["seconds"], r["timestep_s"], r["steps_per_s"],
                         r["evals_per_s"], r["compile_s"], r["ratio_vs_baseline"],
                         r["peak_rss_mb"]] for r in rows])
    return 0


if __name__ == "__main__":
    sys.exit(main())
