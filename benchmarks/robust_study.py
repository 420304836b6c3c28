"""Robust gaits study (issue 16, docs/robust.md): nominal bests against robust bests on unseen
randomised worlds, and the cost of K worlds per genome.

    # 1. the robust sweep (K = 8 worlds, T2 and T16): an ordinary run
    python -m mjx_gait.run experiments/robust.yaml --out runs/robust-k8 --no-video
    # 2. both sweeps' bests over the same 64 unseen worlds (MuJoCo C)
    python benchmarks/robust_study.py evaluate --nominal /work/main/runs/paper-g12 \\
        --robust runs/robust-k8 --worlds 64 --out benchmarks/robust_eval.json
    # 3. generation time against K (MuJoCo C, small population)
    python benchmarks/robust_study.py timing --ks 1,4,8,16 --out benchmarks/robust_timing.json
    # 4. the markdown tables of docs/robust.md
    python benchmarks/robust_study.py table benchmarks/robust_eval.json \\
        benchmarks/robust_timing.json

The unseen worlds come from `worlds.world_key(EVAL_SEED, ..., "fixed")`, a seed no sweep uses,
with the robust sweep's ranges (experiments/robust.yaml); the nominal world is also reported.
"""

from __future__ import annotations

import argparse
import dataclasses
import csv
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mjx_gait import config as config_lib  # noqa: E402
from mjx_gait.sim import genome as genome_lib  # noqa: E402
from mjx_gait.opt import optimizer  # noqa: E402
from mjx_gait.opt import scalarize  # noqa: E402
from mjx_gait.sim import worlds  # noqa: E402
from mjx_gait.evaluate import make_evaluate_fn, make_timing, make_world_evaluate_fn  # noqa: E402

EVAL_SEED = 16_064  # the unseen worlds' seed (no run uses it)
#: The rows compared: the paper's names and their weights.
ROWS = {"T2": (0.0, 1.0, 0.0), "T16": (1 / 3, 1 / 3, 1 / 3)}


def _read_bests(run_dir: Path) -> dict:
    """{paper name: genome (7,)} of the rows of ROWS in a run's results.csv (by weights)."""
    out = {}
    with open(run_dir / "results.csv") as fh:
        for r in csv.DictReader(fh):
            w = np.array([float(r[k]) for k in ("w_a", "w_v", "w_wsm")])
            for name, ref in ROWS.items():
                if np.allclose(w, ref, atol=1e-3) and name not in out:
                    out[name] = np.array([float(r[g]) for g in genome_lib.GENES], np.float32)
    missing = set(ROWS) - set(out)
    if missing:
        raise SystemExit(f"{run_dir}/results.csv: no row with the weights of {sorted(missing)}")
    return out


def _summary(per) -> dict:
    """Per-genome statistics over the worlds of an (N, K) Measures."""
    vib, vel, wsm = (np.asarray(getattr(per, k), np.float64) for k in
                     ("vibration", "velocity", "wsm"))
    fell = np.asarray(per.fallen)
    return {
        "velocity_mean": vel.mean(1), "velocity_p10": np.quantile(vel, 0.1, axis=1),
        "wsm_mean": wsm.mean(1), "wsm_p10": np.quantile(wsm, 0.1, axis=1),
        "vibration_mean": vib.mean(1), "vibration_p90": np.quantile(vib, 0.9, axis=1),
        "fall_rate": fell.mean(1),
    }


def cmd_evaluate(args) -> int:
    cfg = config_lib.load(ROOT / "experiments" / "robust.yaml")
    spec = dataclasses.replace(cfg.world_spec(), count=args.worlds)
    nominal, robust = _read_bests(Path(args.nominal)), _read_bests(Path(args.robust))
    labels = [f"nominal {n}" for n in ROWS] + [f"robust {n}" for n in ROWS]
    x = np.stack([nominal[n] for n in ROWS] + [robust[n] for n in ROWS])
    timing = make_timing(args.seconds, cfg.physics_options())
    t0 = time.perf_counter()
    fn, params = make_world_evaluate_fn(timing, "mujoco", cfg.physics_options(), 1,
                                        cfg.eval_options(), spec)
    key = worlds.world_key(EVAL_SEED, jax.random.key(0), "fixed")
    per = jax.jit(fn)(params, x, key)
    s = _summary(per)
    base, bparams = make_evaluate_fn(timing, "mujoco", cfg.physics_options(), 1,
                                     cfg.eval_options())
    nom = np.asarray(jax.jit(base)(bparams, x).objectives, np.float64)
    wall = time.perf_counter() - t0
    rows = []
    for i, label in enumerate(labels):
        row = {"gait": label, "genome": [float(v) for v in x[i]],
               "nominal_world": {"vibration": nom[i, 0], "velocity": nom[i, 1],
                                 "wsm": nom[i, 2]}}
        row.update({k: float(v[i]) for k, v in s.items()})
        rows.append(row)
    out = {"worlds": args.worlds, "seconds": args.seconds, "eval_seed": EVAL_SEED,
           "ranges": {k: getattr(spec, k) for k in (*worlds.RANGES, "roughness_mm")},
           "nominal_run": str(args.nominal), "robust_run": str(args.robust),
           "wall_s": round(wall, 1), "rows": rows}
    Path(args.out).write_text(json.dumps(out, indent=2, default=float) + "\n")
    print(json.dumps(out, indent=2, default=float))
    return 0


def cmd_timing(args) -> int:
    out = []
    for k in [int(v) for v in args.ks.split(",")]:
        over = [f"ga.population={args.population}", "ga.elite=1", "physics.backend=mujoco",
                f"eval.seconds={args.seconds}", "scalarize.weights=[[0,1,0],[0.333333,0.333333,"
                "0.333334]]"]
        if k > 1:
            over += [f"eval.worlds={k}", "eval.randomize={friction: [0.5, 1.2], mass_scale: "
                     "[0.9, 1.1], servo_scale: [0.8, 1.2], roughness_mm: 5}"]
        cfg = config_lib.apply_overrides({}, over)
        timing = make_timing(cfg.eval.seconds, cfg.physics_options())
        fn, params = make_evaluate_fn(timing, "mujoco", cfg.physics_options(), 1,
                                      cfg.eval_options(), worlds=cfg.world_spec())
        step = jax.jit(optimizer.make_generation_step(cfg, fn, shard=False))
        carry = optimizer.init_carry(cfg)
        carry, _ = step(params, carry, optimizer.generation_key(cfg, 0))  # compile + warm up
        times = []
        for g in range(1, 1 + args.generations):
            t0 = time.perf_counter()
            carry, m = step(params, carry, optimizer.generation_key(cfg, g))
            jax.block_until_ready(m["best_fx"])
            times.append(time.perf_counter() - t0)
        n = 2 * args.population
        rec = {"K": k, "genomes": n, "rollouts": n * k, "seconds": args.seconds,
               "generation_s_median": float(np.median(times)),
               "generation_s": [round(t, 3) for t in times]}
        rec["ms_per_rollout"] = 1e3 * rec["generation_s_median"] / (n * k)
        print(json.dumps(rec), flush=True)
        out.append(rec)
    Path(args.out).write_text(json.dumps({"population": args.population, "weights": 2,
                                          "runs": out}, indent=2) + "\n")
    return 0


def cmd_table(args) -> int:
    ev = json.loads(Path(args.eval).read_text())
    print(f"Over {ev['worlds']} unseen worlds ({ev['seconds']:g} s gaits, seed "
          f"{ev['eval_seed']}):\n")
    print("| gait | velocity mean | velocity p10 | WSM mean | WSM p10 | vibration mean | "
          "vibration p90 | fall rate | f(x) of the means | f(x) of the bad-side 10 % | "
          "nominal world (vib, vel, WSM) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    ref = np.asarray(scalarize.PAPER_REFERENCE, np.float32)
    for r in ev["rows"]:
        nw = r["nominal_world"]
        w = np.asarray(ROWS[r["gait"].split()[-1]], np.float32)
        f = lambda vib, vel, wsm: float(scalarize.tchebycheff(  # noqa: E731
            np.asarray([vib, vel, wsm], np.float32), w, ref))
        print(f"| {r['gait']} | {r['velocity_mean']:.1f} | {r['velocity_p10']:.1f} | "
              f"{r['wsm_mean']:.1f} | {r['wsm_p10']:.1f} | {r['vibration_mean']:.3f} | "
              f"{r['vibration_p90']:.3f} | {r['fall_rate']:.2f} | "
              f"{f(r['vibration_mean'], r['velocity_mean'], r['wsm_mean']):.2f} | "
              f"{f(r['vibration_p90'], r['velocity_p10'], r['wsm_p10']):.2f} | "
              f"{nw['vibration']:.3f}, {nw['velocity']:.1f}, {nw['wsm']:.1f} |")
    if args.timing:
        tm = json.loads(Path(args.timing).read_text())
        print("\n| K | genomes | rollouts | generation (s, median) | ms per rollout |")
        print("|---|---|---|---|---|")
        for r in tm["runs"]:
            print(f"| {r['K']} | {r['genomes']} | {r['rollouts']} | "
                  f"{r['generation_s_median']:.2f} | {r['ms_per_rollout']:.0f} |")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("evaluate", help="bests of two runs over unseen randomised worlds")
    e.add_argument("--nominal", required=True, help="run directory of the nominal sweep")
    e.add_argument("--robust", required=True, help="run directory of the robust sweep")
    e.add_argument("--worlds", type=int, default=64)
    e.add_argument("--seconds", type=float, default=12.0)
    e.add_argument("--out", default="benchmarks/robust_eval.json")
    t = sub.add_parser("timing", help="generation time against K")
    t.add_argument("--ks", default="1,4,8,16")
    t.add_argument("--population", type=int, default=4)
    t.add_argument("--seconds", type=float, default=2.0)
    t.add_argument("--generations", type=int, default=3)
    t.add_argument("--out", default="benchmarks/robust_timing.json")
    b = sub.add_parser("table", help="markdown tables for docs/robust.md")
    b.add_argument("eval")
    b.add_argument("timing", nargs="?")
    args = p.parse_args(argv)
    return {"evaluate": cmd_evaluate, "timing": cmd_timing, "table": cmd_table}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
