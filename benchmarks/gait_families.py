"""Physics diagnostics of a multi-gait run: every gait's best per weight vector re-simulated
with MuJoCo C (the run's model and settings), one line each (docs/gaits.md).

    python benchmarks/gait_families.py runs/all5

Columns: fallen, velocity mm/s, WSM mm, vibration g, lowest torso height m, largest tilt deg,
roll range deg, stance slip mm/s (mean horizontal paw speed in contact), support share
(4, 3, 2, <= 1 paws in contact); * marks the winning gait of the weight vector.
"""
import csv
import sys

import jax
import jax.numpy as jnp
import numpy as np

from mjx_gait import config
from mjx_gait.evaluate import make_evaluate_fn, make_timing
from mjx_gait.sim.genome import GENES


def main(run: str) -> None:
    cfg = config.load(f"{run}/config.yaml")
    gaits = cfg.cpg.gaits()
    rows = list(csv.DictReader(open(f"{run}/results_seeds.csv")))
    names = list(dict.fromkeys(r["name"] for r in rows))
    winner = {r["name"]: r.get("gait", gaits[0])
              for r in csv.DictReader(open(f"{run}/results.csv"))}
    best = {}  # (weight vector, gait) -> its best row over the seeds ("gait/seed" labels)
    for r in rows:
        key = (r["name"], r["seed"].split("/")[0] if len(gaits) > 1 else gaits[0])
        if key not in best or float(r["fx"]) < float(best[key]["fx"]):
            best[key] = r
    order = [(g, n) for g in gaits for n in names]
    batch = np.array([[float(best[(n, g)][x]) for x in GENES] + [gaits.index(g)]
                      for g, n in order], np.float32)
    opts = cfg.physics_options()
    fn, params = make_evaluate_fn(make_timing(cfg.eval.seconds, opts), "mujoco", opts,
                                  eval_options=cfg.eval_options())
    d = jax.tree.map(np.asarray, jax.jit(fn)(params, jnp.asarray(batch)).details)
    print("gait  T     fell    vel    WSM   vib   minH_m tilt  roll  slip  support 4,3,2,<=1")
    for i, (g, n) in enumerate(order):
        mark = "*" if winner[n] == g else " "
        print(f"{g:5s} {n:4s}{mark} {bool(d.fallen[i])!s:5s} {d.velocity[i]:6.1f} "
              f"{d.wsm[i]:6.1f} {d.vibration[i]:.3f} {d.min_height_m[i]:.3f} "
              f"{d.max_tilt_deg[i]:5.1f} {d.roll_range_deg[i]:5.1f} {d.stance_slip[i]:5.1f} "
              + " ".join(f"{v:.2f}" for v in d.support_share[i]))


if __name__ == "__main__":
    main(sys.argv[1])
