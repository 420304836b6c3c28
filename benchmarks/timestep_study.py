"""Timestep study: the objectives of 8 varied genomes at several physics steps vs 1 ms.

    python benchmarks/timestep_study.py [--seconds 12] [--backend mujoco] [--out docs/timestep.md]

Picks the model timestep as the largest dt whose velocity and WSM stay within 5 % (vibration
10 %) of the 1 ms reference on every genome. Velocity errors are relative to
max(|v_ref|, 20 mm/s) so a gait that barely moves does not dominate; WSM relative to
max(|wsm_ref|, 20 mm) (the paper's WSM over the paws in contact crosses zero), vibration to
max(|vib_ref|, 0.05 g). A last table cross-checks MJX against MuJoCo C at the chosen dt.
The issue asked for dt = 1, 2, 4, 8 ms; 3, 5 and 6 ms are added because they divide the 30 ms
sample period (4 and 8 ms sample every 28 / 32 ms instead). A second table varies the solver
iterations at the chosen dt.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from mjx_gait.sim import model
from mjx_gait.evaluate import Evaluator

# (A_FL, A_HL, K_FL, K_HL, O_FL, O_HL, w_sw): stand, slow, medium, fast, asymmetric...
GENOMES = np.array([
    [1, 1, 30, 30, 0, 0, 6],          # standing (stepping in place)
    [20, 20, 40, 20, 0, 5, 3],         # slow crawl
    [30, 30, 45, 15, 0, 10, 6],        # medium
    [45, 40, 50, 5, -5, 15, 11],       # fast: large A, straight hind knee, O_HL back
    [55, 50, 65, 10, -10, 10, 12],     # faster, wide
    [40, 20, 60, 30, -15, 0, 8],       # fore-dominant
    [15, 45, 40, 5, 5, 15, 9],         # hind-dominant
    [35, 35, 55, 25, -8, 12, 4],       # slow, large steps
], dtype=np.float32)
TOL = {"velocity": 0.05, "wsm": 0.05, "vibration": 0.10}


def rel_errors(obj, ref):
    vel = np.abs(obj[:, 1] - ref[:, 1]) / np.maximum(np.abs(ref[:, 1]), 20.0)
    # floors: the paper's WSM (paws in contact) crosses 0 and a standing gait barely vibrates
    wsm = np.abs(obj[:, 2] - ref[:, 2]) / np.maximum(np.abs(ref[:, 2]), 20.0)
    vib = np.abs(obj[:, 0] - ref[:, 0]) / np.maximum(np.abs(ref[:, 0]), 0.05)
    return {"velocity": vel.max(), "wsm": wsm.max(), "vibration": vib.max()}


def run(seconds, backend, dts, iterations=None):
    out = {}
    for dt in dts:
        opts = model.PhysicsOptions(timestep_s=dt, iterations=iterations,
                                    ls_iterations=None if iterations is None else
                                    max(6, 2 * iterations))
        ev = Evaluator(seconds, backend=backend, options=opts)
        t = time.perf_counter()
        r = ev(GENOMES)
        obj = np.asarray(r.objectives)
        out[dt] = (obj, np.asarray(r.details.fallen), time.perf_counter() - t)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--backend", default="mujoco", choices=("mujoco", "mjx"))
    p.add_argument("--out", default=None, help="write the tables as Markdown to this file")
    p.add_argument("--no-crosscheck", action="store_true", help="skip the MJX cross-check")
    args = p.parse_args(argv)
    dts = [0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.008]
    res = run(args.seconds, args.backend, dts)
    ref = res[0.001][0]
    lines = [f"# Timestep study ({args.backend} backend, {args.seconds:g} s, 8 genomes, "
             f"solver as in the XML)", "",
             "Max error over the 8 genomes vs dt = 1 ms (velocity relative to max(|v|, 20 mm/s), "
             "WSM to max(|WSM|, 20 mm), vibration to max(|vib|, 0.05 g)); the model's defaults "
             "(physics, measure and cpg keys of the run config).",
             "", "| dt (ms) | velocity | wsm | vibration | fallen | within tolerance |",
             "|---|---|---|---|---|---|"]
    chosen = 0.001
    for dt in dts:
        obj, fallen, _ = res[dt]
        e = rel_errors(obj, ref)
        ok = all(e[k] <= TOL[k] for k in TOL) and not fallen.any()
        if ok:
            chosen = dt
        lines.append(f"| {dt * 1e3:g} | {e['velocity']:.1%} | {e['wsm']:.1%} | "
                     f"{e['vibration']:.1%} | {int(fallen.sum())} | {'yes' if ok else 'no'} |")
    lines += ["", f"Largest dt within tolerance: **{chosen * 1e3:g} ms**.", "",
              "Reference objectives at 1 ms (vibration g, velocity mm/s, wsm mm):", "",
              "| genome | vibration | velocity | wsm |", "|---|---|---|---|"]
    for g, o in zip(GENOMES, ref):
        lines.append(f"| {','.join(f'{v:g}' for v in g)} | {o[0]:.3f} | {o[1]:.1f} | {o[2]:.1f} |")
    # Solver iterations at the chosen dt, against the XML's setting at 1 ms.
    lines += ["", f"Solver iterations at dt = {chosen * 1e3:g} ms (ls_iterations = max(6, 2 it)), "
              "error vs the 1 ms reference:", "",
              "| iterations | velocity | wsm | vibration | fallen |", "|---|---|---|---|---|"]
    for it in (1, 2, 3, 5, 20):
        obj, fallen, _ = run(args.seconds, args.backend, [chosen], iterations=it)[chosen]
        e = rel_errors(obj, ref)
        lines.append(f"| {it} | {e['velocity']:.1%} | {e['wsm']:.1%} | {e['vibration']:.1%} | "
                     f"{int(fallen.sum())} |")
    if args.backend == "mujoco" and not args.no_crosscheck:
        obj_c, _, _ = res[chosen]
        mjx = run(args.seconds, "mjx", [chosen])[chosen][0]
        lines += ["", f"MJX (float32) against MuJoCo C (float64) at dt = {chosen * 1e3:g} ms, "
                  "per genome (vibration g, velocity mm/s, wsm mm):", "",
                  "| genome | MuJoCo C | MJX | velocity diff |", "|---|---|---|---|"]
        for g, a, b in zip(GENOMES, obj_c, mjx):
            lines.append(f"| {','.join(f'{v:g}' for v in g)} | {a[0]:.3f}, {a[1]:.1f}, "
                         f"{a[2]:.1f} | {b[0]:.3f}, {b[1]:.1f}, {b[2]:.1f} | "
                         f"{b[1] - a[1]:+.1f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
