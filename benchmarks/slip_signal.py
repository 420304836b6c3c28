"""Does the evolved supervisor's slip signal see a slippery floor before the fast trot falls?

A diagnostic for docs/closed-loop.md (the screened-pool study, "The senses do see the slippery
floors in time"): the trot of genome 9 of that study's pool (the quick sweep's T9) alone, run
through `policy.POLICY` with only `w_slip` = 1 and `up` = 3 (the maximum: it never switches),
so that the logged alarm is the filtered slip signal (the paws' mean horizontal speed in
contact / 50 mm/s); 32 flat and 32 slippery changing-floor worlds (`evolve.changing_floors`,
seed 500, kinds flat and slippery in turn), 12 s, MuJoCo C. Prints, per window of time, the
alarm on the flat and the upright slippery worlds (mean [min, max]) and the AUC separating
them, and when the trot's first fall sample (the height rule) comes on the slippery worlds.

    python benchmarks/slip_signal.py        # about 2 minutes on a 2-core CPU
"""

import numpy as np

from mjx_gait.loop import evolve, policy, simulator

TROT = [59.3852577, 42.5307121, 72.3772659, 15.0, -9.69262886, 1.26535606, 8.40699196]
WINDOWS_S = ((0.5, 1.5), (1.5, 3.0), (3.0, 5.0))


def auc(a, b) -> float:
    """P(a > b) over all pairs (ties half): 1 when every a is above every b."""
    a, b = np.asarray(a)[:, None], np.asarray(b)[None]
    return float((a > b).mean() + 0.5 * (a == b).mean())


def main(worlds: int = 64, seed: int = 500):
    pool = np.asarray([TROT], np.float32)
    st = evolve.Study(12.0, families=("trot",))
    w, info = evolve.changing_floors(seed, worlds, kinds=("flat", "slippery"))
    genes = np.array([0, 0, 0, 1, 0, 0, 3.0, 0.5, 0.3, 3.0, 0.5, 0.0, 0.0], np.float32)
    p = policy.params(np.repeat(genes[None], worlds, 0), pool,
                      sample_s=st.timing.sample_period_s)
    out, log = st.sim.rollout(policy.POLICY, st.opts, np.repeat(pool, worlds, 0), p,
                              models=simulator.models(st.sim, w))
    f, _ = simulator.measures(out, st.sim, st.timing)
    alarm = np.asarray(log["sup"].alarm)  # (K, samples)
    z = np.asarray(f["com"])[..., 1:, 2]
    t = np.arange(alarm.shape[1]) * st.timing.sample_period_s
    low = z < st.sim.robot.fall.height_m
    flat = info["kind"] == "flat"
    for lo, hi in WINDOWS_S:
        sel = (t >= lo) & (t < hi)
        a = alarm[:, sel].mean(1)
        up = ~flat & ~low[:, sel].any(1)
        print(f"{lo}-{hi} s: slip alarm flat {a[flat].mean():.3f} [{a[flat].min():.3f}, "
              f"{a[flat].max():.3f}], slippery {a[up].mean():.3f} [{a[up].min():.3f}, "
              f"{a[up].max():.3f}] ({int(up.sum())} upright); AUC {auc(a[up], a[flat]):.3f}")
    first = [t[np.argmax(r)] for r, s in zip(low, ~flat) if s and r.any()]
    print(f"first fall sample on the slippery worlds: {len(first)} of {int((~flat).sum())}; "
          f"s at the 0/25/50/75/100th percentiles {np.round(np.percentile(first, [0, 25, 50, 75, 100]), 2).tolist() if first else []}")


if __name__ == "__main__":
    main()
