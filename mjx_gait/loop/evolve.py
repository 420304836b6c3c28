"""The evolved switching supervisor (`mjx-gait steer evolve`): `loop/policy.py`'s genome tuned by
the project's own optimisers over changing-floor worlds, then scored on held-out worlds against
today's tilt switcher and every single gait (docs/closed-loop.md#the-evolved-supervisor).

Worlds (`changing_floors`, MuJoCo C, one model per world): the robot starts on a flat floor;
at an edge x_e ~ U(EDGE_M) the floor becomes one of

  flat      nothing changes (the fast gait is right all the way)
  rough     node heights uniform in [-a, 0], a ~ U(ROUGH_MM)
  slope     a valley: down at a grade of U(SLOPE_DEG) to a depth d ~ U(DEPTH_MM), flat for
            0.3 m, back up at the same grade
  slippery  the paw-floor friction is U(SLIPPERY) everywhere (one floor geom: friction cannot
            change at the edge) and the floor beyond the edge is mildly rough, a ~ U(MILD_MM)

in equal shares; elsewhere friction ~ U(FRICTION). One generation: P candidates x K training
worlds (new worlds every generation; `--crn`: the same K every generation) in one batch of
closed-loop rollouts; the objectives are the mean distance (mm, maximised), the share of
worlds fallen (minimised) and the mean vibration over the upright worlds (g, minimised).
`--reeval-elite k` keeps an archive of the k best so far, re-scored on fresh worlds every
generation (`loop/selection.py`). After the last generation the final population (and the
archive) is scored on `validation` worlds (their own seed) and the supervisor chosen there:
the fewest falls, then the longest distance. The test worlds (`--test-worlds`, another seed)
are seen only by the final comparison, as are today's study's flat-then-35-mm-rough worlds
(`loop/switching.py`); every row there carries 95 % bootstrap intervals over the worlds
(`loop/stats.py`) and the evolved rows whether they dominate the single gaits outside them.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import jax
import numpy as np

from mjx_gait.app import runpaths
from mjx_gait.loop import selection, simulator, stats
from mjx_gait.loop.frontplot import plot_front
from mjx_gait.loop.options import START_ON, EvolveOptions
from mjx_gait.sim import model

KINDS = ("flat", "rough", "slope", "slippery")
FLOOR_MM = 60.0  # the height field's depth h: every kind's floor lies in [-h, 0]
EDGE_M = (0.3, 0.9)
ROUGH_MM = (20.0, 40.0)
MILD_MM = (8.0, 20.0)
SLOPE_DEG = (4.0, 10.0)
DEPTH_MM = (25.0, 55.0)
FRICTION = (0.6, 1.0)
SLIPPERY = (0.25, 0.45)
#: Seeds of the validation and test world sets (the training worlds' and the elite archive's
#: fresh worlds': `selection.train_seed`, `selection.reeval_seed`).
VALIDATION_SEED, TEST_SEED = 500, 1000
#: The held-out rows' bound (`stats.oracle`): one single gait per world, chosen knowing it.
ORACLE = "bound: per world the farthest single gait that did not fall"
#: Seed of the screening worlds (`EvolveOptions.screen_worlds`): apart from every other set.
SCREEN_SEED = 300


def changing_floors(seed: int, count: int, kinds=KINDS):
    """`count` changing-floor worlds from `seed` (kinds in turn, so equal shares).

    Returns:
      (worlds.Worlds with friction (K,) and terrain (K, nrow * ncol) normalised heights,
      info: dict of (K,) arrays: kind (names), edge_m, and the kind's parameter: amplitude
      mm (rough, slippery), grade deg (slope), 0 (flat)).
    """
    from mjx_gait.sim import worlds as worlds_lib
    rng = np.random.default_rng(seed)
    x = model.TERRAIN_X[0] + model.TERRAIN_CELL_M * np.arange(model.TERRAIN_NCOL)
    shape = (model.TERRAIN_NROW, model.TERRAIN_NCOL)
    terrain = np.ones((count,) + shape)
    friction = rng.uniform(*FRICTION, count)
    kind = np.array([kinds[i % len(kinds)] for i in range(count)])
    edge = rng.uniform(*EDGE_M, count)
    param = np.zeros(count)
    for i in range(count):
        beyond = x >= edge[i]
        if kind[i] in ("rough", "slippery"):
            a = rng.uniform(*(ROUGH_MM if kind[i] == "rough" else MILD_MM))
            noise = 1.0 - rng.uniform(0.0, a / FLOOR_MM, shape)
            terrain[i][:, beyond] = noise[:, beyond]
            param[i] = a
            if kind[i] == "slippery":
                friction[i] = rng.uniform(*SLIPPERY)
        elif kind[i] == "slope":
            grade = np.tan(np.radians(rng.uniform(*SLOPE_DEG)))
            depth = rng.uniform(*DEPTH_MM) * 1e-3
            run = depth / grade
            s = x - edge[i]
            z = np.where(s < 0, 0.0, np.where(s < run, grade * s, np.where(
                s < run + 0.3, depth, np.maximum(depth - grade * (s - run - 0.3), 0.0))))
            terrain[i][:, :] = 1.0 - z / (FLOOR_MM * 1e-3)
            param[i] = np.degrees(np.arctan(grade))
        elif kind[i] != "flat":
            raise ValueError(f"world kind: must be one of {KINDS}, got {kind[i]!r}")
    w = worlds_lib.Worlds(friction.astype(np.float32), None, None,
                          terrain.reshape(count, -1).astype(np.float32))
    return w, {"kind": kind, "edge_m": edge, "param": param}


class Study:
    """The simulator (`loop/simulator.py`) and the world sets of one study."""

    def __init__(self, seconds: float, tau_s: float = 0.5, probe: bool = True,
                 families=("crawl",), floor_mm: float = FLOOR_MM, noise: float = 0.0,
                 noise_seed: int = 0, robot: str | None = None, combine: str = "sum",
                 start_on: str = "first", floor_sides_m: float = 0.0):
        from mjx_gait.loop import closedloop, policy, senses
        if combine not in policy.COMBINE:
            raise ValueError(f"combine: must be one of {', '.join(policy.COMBINE)}, got "
                             f"{combine!r}")
        if start_on not in START_ON:
            raise ValueError(f"start_on: must be one of {', '.join(START_ON)}, got {start_on!r}")
        # the policy's rule of combining its signals (policy.COMBINE), and where a loop across
        # families starts: on the first family, or on each supervisor's fast gait's family
        self.combine, self.start_on = combine, start_on
        # robot: a name or robot.yaml path (None: the default, the ERS-7); the loop binds it
        # floor_sides_m: flat shoulders beside the 1 m wide floor (0: a ledge of floor_mm there)
        options = simulator.options_of(robot, rough_floor_mm=floor_mm, probe=probe,
                                       floor_sides_m=floor_sides_m)
        self.floor_sides_m = floor_sides_m
        self.robot = robot
        self.sim, self.timing = simulator.make(seconds, options)
        families = tuple(families)
        # One family: the loop of today's switcher; several: the loop switches families too,
        # starting on the first (`LoopOptions.families`). noise: the robot's real senses x
        # noise (docs/closed-loop.md#real-senses; 0: the ideal senses).
        self.families = families
        self.opts = closedloop.LoopOptions(tau_s=tau_s, gait=families[0],
                                           families=families if len(families) > 1 else (),
                                           senses=senses.for_robot(self.sim.robot, noise,
                                                                   noise_seed))
        self.seconds = seconds
        self.probe = probe
        self.noise, self.noise_seed = noise, noise_seed

    def with_noise(self, noise: float):
        """This study (the same simulator) with the robot's senses x `noise` instead."""
        import copy

        from mjx_gait.loop import senses
        other = copy.copy(self)
        other.noise = noise
        other.opts = dataclasses.replace(self.opts, senses=senses.for_robot(
            self.sim.robot, noise, self.noise_seed))
        return other

    def models(self, seed: int, count: int):
        w, info = changing_floors(seed, count)
        return simulator.models(self.sim, w), info

    def measures(self, out):
        return simulator.measures(out, self.sim, self.timing)[1]

    def run(self, supervisor, starts, params, models, opts=None):
        """Rollouts of len(starts) robots; returns (measures, log)."""
        out, log = self.sim.rollout(supervisor, self.opts if opts is None else opts, starts,
                                    params, models=models)
        return self.measures(out), log

    def pool_family(self, pool_family):
        """The policy's pool_family for this study's loop (None with one family)."""
        return None if len(self.families) == 1 else np.asarray(pool_family, np.int32)

    def policies(self, genes, pool, models, pool_family=None):
        """`policy.POLICY` genomes (P, 13 or 14) each in every world: (measures over P x K robots,
        row p * K + k, log). pool_family: (G,) each pool gait's index into the families."""
        genes = np.asarray(genes, np.float32)
        sup, starts, p = self.policy_params(np.repeat(genes, len(models), axis=0), pool,
                                            pool_family)
        return self.run(sup, starts, p, list(models) * len(genes))

    def policy_params(self, genes, pool, pool_family=None):
        """This study's policy for genomes (N, 13 or 14): (its supervisor, `policy.COMBINE` of the
        study's rule; the start gaits (N, 7), each genome's fast gait; `policy.params`, starting
        each run on its fast gait's family with start_on "fast" and several families)."""
        from mjx_gait.loop import policy
        fam = None if pool_family is None else self.pool_family(pool_family)
        p = policy.params(genes, pool, sample_s=self.timing.sample_period_s, pool_family=fam,
                          start_on_fast=fam is not None and self.start_on == "fast")
        starts = np.asarray(pool, np.float32)[np.asarray(p["fast_index"])]
        return policy.COMBINE[self.combine], starts, p


def per_candidate(m, count: int, seconds: float) -> np.ndarray:
    """(P, 3) distance mm (mean), fallen share, vibration g (mean over the upright worlds; the
    fallen worlds' mean when all fell) from measures over P x count robots."""
    dist = np.asarray(m.velocity).reshape(-1, count) * seconds
    fallen = np.asarray(m.fallen).reshape(-1, count)
    vib = np.asarray(m.vibration).reshape(-1, count)
    upright = np.where(fallen.all(1, keepdims=True), True, ~fallen)
    v = np.sum(vib * upright, 1) / np.sum(upright, 1)
    return np.stack([dist.mean(1), fallen.mean(1), v], 1).astype(np.float32)


SIGNS = np.array([-1.0, 1.0, 1.0], np.float32)  # distance max, falls min, vibration min
OBJECTIVES = ("distance_mm", "fallen_share", "vibration_g")


#: Front members (of the validation front, spread over its distances) also scored held out.
MAX_FRONT = 8
MOVING_MM_S = 10.0


def run_gaits(run_dir) -> np.ndarray:
    """A run's best gaits that walk faster than MOVING_MM_S (its results.csv, read by
    `results.load_results`), fastest first: (G, 7) float32.

    Raises:
      FileNotFoundError / ValueError: one line naming the file and what is wrong.
    """
    from mjx_gait.app import results, rundir
    path = Path(run_dir) / "results.csv"
    if not path.is_file():
        raise FileNotFoundError(f"--gaits-from: {path}: not found (a run directory has one)")
    try:
        rows = results.load_results(run_dir)
    except rundir.RunDirError as e:
        raise ValueError(f"--gaits-from: {e}") from None
    if not rows or "velocity" not in rows[0].objective_names:
        raise ValueError(f"--gaits-from: {path}: no rows, or no velocity objective")
    cfg = rows[0].config
    if cfg is not None and tuple(cfg.cpg.gaits()) != ("crawl",):
        raise ValueError(f"--gaits-from: {path}: the pool takes crawl gaits only")
    v = rows[0].objective_names.index("velocity")
    moving = sorted((r for r in rows if r.objectives[v] > MOVING_MM_S),
                    key=lambda r: -r.objectives[v])
    return np.array([r.genome for r in moving], np.float32).reshape(-1, 7)


def pool_of(opts: EvolveOptions):
    """The gait pool of `steer evolve`: `gaits` (default the switching study's two), then the
    gaits of `gaits_from`, duplicates dropped; each genome in each of `families` (family-major).
    Returns (pool (G, 7), pool_family (G,) indices into the families)."""
    from mjx_gait.loop import switching
    pool = [np.asarray(switching.default_gaits(opts.robot) if opts.gaits is None else opts.gaits,
                       np.float32)]
    if opts.gaits_from:
        pool.append(run_gaits(opts.gaits_from))
    pool = np.concatenate(pool)
    _, first = np.unique(pool, axis=0, return_index=True)
    pool = pool[np.sort(first)]
    families = list(opts.families)
    if len(pool) * len(families) < 2:
        raise ValueError("--gaits: the pool needs at least two gaits (or two --families)")
    fam = np.repeat(np.arange(len(families), dtype=np.int32), len(pool))
    return np.tile(pool, (len(families), 1)), fam


#: Written once the search and the validation are done (`evolve`): a run stopped later (in the
#: held-out comparison) goes on from it when started again with the same options.
CHECKPOINT = "validation.json"


def evolve(opts: EvolveOptions, log=print) -> dict:
    """Runs the optimisation and the held-out comparison; writes opts.out/{supervisor.json,
    front.csv, heldout.json, front.png} (and CHECKPOINT after the validation: started again
    with the same options, a run stopped after it goes on to the held-out comparison without
    searching again); returns the held-out results ({set: rows}).

    Raises:
      ValueError: bad options, or a CHECKPOINT in opts.out from other options (without force).
    """
    from mjx_gait.loop import policy

    out_dir = Path(opts.out)
    if opts.probe_rate and opts.no_probe:
        raise ValueError("--probe-rate: needs the chest probe (drop --no-probe)")
    done = _checkpoint(out_dir / CHECKPOINT, opts)
    pool, fam = pool_of(opts)
    families = tuple(opts.families)
    log(f"pool of {len(pool)} gaits in {', '.join(families)}; {opts.algorithm}, population "
        f"{opts.population}, {opts.generations} generations x {opts.train_worlds} worlds, "
        f"{opts.seconds:g} s" + (f"; real senses, noise x {opts.noise:g} (held out: x "
                                 f"{opts.noise if opts.test_noise is None else opts.test_noise:g})"
                                 if opts.noise or opts.test_noise else ""))
    study = Study(opts.seconds, opts.tau_s, probe=not opts.no_probe, families=families,
                  noise=opts.noise, noise_seed=opts.seed, robot=opts.robot,
                  combine=opts.combine, start_on=opts.start_on,
                  floor_sides_m=opts.floor_sides)
    log(simulator.header(opts.robot))
    if done is None:
        done = _search_and_validate(opts, study, pool, fam, log)
        runpaths.write_output(out_dir, CHECKPOINT, json.dumps(done) + "\n")
    else:
        log(f"{out_dir}/{CHECKPOINT}: the search and validation of these options are done; "
            "going on to the held-out comparison")
    pool, fam = np.asarray(done["pool"], np.float32), np.asarray(done["pool_family"], np.int32)
    final, val = np.asarray(done["final"], np.float32), np.asarray(done["validation"])
    front, members = np.asarray(done["front"], bool), np.asarray(done["members"], int)
    chosen = final[done["chosen"]]
    test_noise = opts.noise if opts.test_noise is None else opts.test_noise
    tested = study if test_noise == opts.noise else study.with_noise(test_noise)
    held = heldout(tested, chosen, pool, opts, final[members], pool_family=fam)
    record = {"genes": chosen.tolist(), "decoded": policy.decode(chosen),
              "pool": pool.tolist(), "families": list(families),
              "pool_family": fam.tolist(), "fast_gait": int(policy.pool_index(chosen[11], len(pool))),
              "calm_gait": int(policy.pool_index(chosen[12], len(pool))),
              "algorithm": opts.algorithm, "population": opts.population,
              "generations": opts.generations, "train_worlds": opts.train_worlds,
              "validation_worlds": opts.validation_worlds, "seconds": opts.seconds,
              "probe": not opts.no_probe, "probe_rate": opts.probe_rate,
              "floor_sides_m": opts.floor_sides, "train_s": done["train_s"], "crn": opts.crn,
              "reeval_elite": opts.reeval_elite, "robot": opts.robot,
              "combine": opts.combine, "start_on": opts.start_on, "choose": opts.choose,
              "history": done["history"]}
    if done.get("screen") is not None:
        record["screen"] = done["screen"]
    if opts.noise or test_noise:  # real senses (without: the record of before the option)
        record.update(noise=opts.noise, test_noise=test_noise)
    if done.get("archive") is not None:
        record["chosen_from"] = done["chosen_from"]
        record["archive"] = done["archive"]
    runpaths.write_output(out_dir, "supervisor.json", json.dumps(record, indent=1) + "\n")
    runpaths.write_output(out_dir, "heldout.json", json.dumps(held, indent=1) + "\n")
    plot_front(out_dir / "front.png", val, front, val[done["chosen"]], held)
    log(f"wrote {out_dir}/supervisor.json, front.csv, heldout.json, front.png")
    return held


def _options_key(opts: EvolveOptions) -> dict:
    """The options a CHECKPOINT belongs to: all but where the outputs go and --force."""
    return {k: v for k, v in json.loads(json.dumps(dataclasses.asdict(opts))).items()
            if k not in ("out", "force")}


def _checkpoint(path: Path, opts: EvolveOptions):
    """The CHECKPOINT at `path` of these options (None: none, or --force starts over)."""
    if opts.force or not path.is_file():
        return None
    key = _options_key(opts)
    try:
        done = json.loads(path.read_text())
        same = done["options"] == key
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a steer evolve checkpoint ({e}); remove it or use "
                         "--force to start over") from None
    if not same:
        diff = sorted(k for k in set(done["options"]) | set(key)
                      if done["options"].get(k) != key.get(k))
        raise ValueError(f"{path}: from other options ({', '.join(diff)}); use the same "
                         "options to go on, or --force to start over")
    return done


def _search_and_validate(opts: EvolveOptions, study: Study, pool, fam, log) -> dict:
    """Screening, the search and the choice on the validation worlds; writes front.csv and
    returns what the held-out comparison and supervisor.json need (CHECKPOINT's content)."""
    from mjx_gait.opt import ga, search
    from mjx_gait.opt import optimizer as optimizer_lib
    from mjx_gait.opt.algorithm import Problem
    from mjx_gait.loop import policy

    out_dir = Path(opts.out)
    screen = None
    if opts.screen_worlds:
        pool, fam, screen = screen_pool(study, pool, fam, opts.screen_worlds, log)
    names, lower, upper = policy.genome(opts.probe_rate)
    box = search.Box(lower, upper, names)
    problem = Problem(1, np.full((1, 3), 1 / 3, np.float32), SIGNS, box)
    entry = optimizer_lib.REGISTRY[opts.algorithm]
    algo = entry.make(problem, *[ga.GAOptions(population=opts.population,
                                              generations=opts.generations)
                                 if s == "ga" else _default_options(s) for s in entry.sections])
    state = {"generation": 0, "archive": (selection.empty(opts.reeval_elite, len(names))
                                          if opts.reeval_elite else None)}

    def evaluate(cands):
        g = state["generation"]
        models, _ = study.models(selection.train_seed(g, opts.crn), opts.train_worlds)
        state["generation"] += 1
        m, _ = study.policies(cands, pool, models, fam)
        scores = per_candidate(m, opts.train_worlds, opts.seconds)
        if state["archive"] is not None:
            state["archive"] = reeval_archive(study, state["archive"], cands, scores, g, pool,
                                              fam, opts, log)
        return scores, np.zeros(len(cands), bool)

    t0 = time.perf_counter()
    gens = search.minimize(algo, problem, evaluate, opts.generations, jax.random.key(opts.seed),
                           ideal=np.array([-3000.0, 0.0, 0.0], np.float32),
                           scale=np.array([1000.0, 1.0, 1.0], np.float32), log=log)
    train_s = time.perf_counter() - t0
    # The final population (and, with reeval_elite, the archive's members) on validation.
    final, source = selection.candidates(gens[-1].candidates, state["archive"])
    models, _ = study.models(VALIDATION_SEED, opts.validation_worlds)
    m, _ = study.policies(final, pool, models, fam)
    val = per_candidate(m, opts.validation_worlds, opts.seconds)
    front = search.pareto_mask(val * SIGNS)
    if opts.choose == "safest":  # the pool's gaits alone on the same validation worlds
        rows = []
        for i, _, part in alone(study, pool, fam, models):
            d, f = _per_world(part, opts.seconds)
            rows.append({"controller": i, "distance_mm": float(d.mean()), "falls": int(f.sum())})
        _, safest = stats.fastest_and_safest(rows)  # the fewest falls, then the farthest
        share = safest["falls"] / opts.validation_worlds
        order = selection.order_under(val, share)
        log(f"the safest pool gait on validation: gait {safest['controller']}, "
            f"{safest['distance_mm']:.4g} mm, fallen share {share:.4g}")
    else:
        order = selection.order(val)  # fewest falls, then farthest
    log(f"chosen on {opts.validation_worlds} validation worlds"
        + (f" (from the {source[order[0]]})" if opts.reeval_elite else "") + ": "
        + ", ".join(f"{k} {v:.4g}" for k, v in zip(OBJECTIVES, val[order[0]])))
    rows = [",".join(("front",) + OBJECTIVES + names)]
    rows += [",".join([str(int(front[i]))] + [f"{v:.6g}" for v in val[i]]
                      + [f"{v:.6g}" for v in final[i]]) for i in np.argsort(-val[:, 0])]
    runpaths.write_output(out_dir, "front.csv", "\n".join(rows) + "\n")  # atomic, made if new
    members = np.nonzero(front & (np.arange(len(final)) != order[0]))[0]  # chosen: scored anyway
    members = members[np.argsort(-val[members, 0])]  # farthest first, at most MAX_FRONT kept
    if len(members):
        members = members[np.unique(np.linspace(0, len(members) - 1, MAX_FRONT).round()
                                    .astype(int))]
    archive = state["archive"]
    return {"options": _options_key(opts), "pool": np.asarray(pool).tolist(),
            "pool_family": np.asarray(fam).tolist(), "screen": screen,
            "final": np.asarray(final).tolist(), "validation": np.asarray(val).tolist(),
            "front": np.asarray(front).tolist(), "chosen": int(order[0]),
            "members": np.asarray(members).tolist(), "train_s": train_s,
            "chosen_from": None if archive is None else str(source[order[0]]),
            "archive": None if archive is None else selection.record(archive, OBJECTIVES),
            "history": [{"seconds": g.seconds,
                         "best_distance_mm": float(g.objectives[:, 0].max()),
                         "least_fallen_share": float(g.objectives[:, 1].min())}
                        for g in gens]}


def reeval_archive(study: Study, archive, cands, scores, generation: int, pool, fam,
                   opts: EvolveOptions, log=print):
    """One generation of the elite archive (`loop/selection.py`): the candidates just scored
    (`scores`, (C, 3)) join it, then its k best are scored on fresh worlds (opts.train_worlds
    of them, `selection.reeval_seed`) and their running means updated. Returns the archive."""
    archive = selection.admit(archive, cands, scores)
    genes = selection.members(archive)
    models, _ = study.models(selection.reeval_seed(generation), opts.train_worlds)
    m, _ = study.policies(genes, pool, models, fam)
    fresh = np.zeros_like(archive.objectives)
    fresh[:len(genes)] = per_candidate(m, opts.train_worlds, opts.seconds)
    archive = selection.update(archive, fresh)
    log(f"  archive of {len(genes)}, re-scored on {opts.train_worlds} fresh worlds; its best: "
        + ", ".join(f"{k} {v:.4g}" for k, v in zip(OBJECTIVES, archive.objectives[0]))
        + f" over {int(archive.counts[0])} world sets")
    return archive


def _default_options(section):
    from mjx_gait.opt import cmaes, moead
    return {"moead": moead.MOEADOptions, "cmaes": cmaes.CMAESOptions}[section]()


def heldout(study: Study, chosen, pool, opts: EvolveOptions, front=None, log=print,
            pool_family=None) -> dict:
    """The comparison on the test worlds: the evolved supervisor, today's tilt switcher (its
    defaults, between the issue's two gaits), each gait of the pool alone; and the same on
    today's study's worlds (flat until 0.5 m, then 35 mm rough). Returns {set: rows}."""
    from mjx_gait.loop import switching
    from mjx_gait.loop import supervisors as sv

    pool = np.asarray(pool, np.float32)
    sets = {}
    models, info = study.models(TEST_SEED, opts.test_worlds)
    sets[f"{opts.test_worlds} changing-floor test worlds"] = (study, models, info["kind"])
    w35, options = switching.draw_worlds(opts.test_worlds, 35.0, TEST_SEED, study.robot)
    old = Study(opts.seconds, opts.tau_s, study.probe, study.families, options.rough_floor_mm,
                study.noise, study.noise_seed, study.robot, study.combine, study.start_on,
                study.floor_sides_m)
    m35 = simulator.models(old.sim, w35)
    fam = np.zeros(len(pool), np.int32) if pool_family is None else np.asarray(pool_family)
    sets[f"{opts.test_worlds} flat-then-35-mm-rough worlds"] = (old, m35, None)
    out = {}
    for name, (st, models, kinds) in sets.items():
        k = len(models)
        rows = []
        per_world = {}  # controller -> (distance mm (K,), fallen (K,)): the paired test
        for i, family, part in alone(st, pool, fam, models):
            label = f"gait {i} alone" + (f" ({family})" if len(st.families) > 1 else "")
            rows.append(_row(label, part, st.seconds, kinds))
            per_world[label] = _per_world(part, st.seconds)
        two = switching.default_gaits(st.robot)[:2]  # the ERS-7's: DEFAULT_GAITS
        p = sv.switcher_params(k, two, up_deg=12.0, down_deg=3.0, tau_s=0.5, dwell_s=1.0,
                               sample_s=st.timing.sample_period_s)
        crawl = dataclasses.replace(st.opts, gait="crawl", families=())  # today's switcher
        m, _ = st.run(sv.SWITCHER, np.repeat(two[:1], k, 0), p, models, crawl)
        rows.append(_row("tilt switcher (12/3 deg)", m, st.seconds, kinds))
        genes = np.asarray(chosen, np.float32)[None]
        if front is not None and len(front):
            genes = np.concatenate([genes, np.asarray(front, np.float32)])
        m, lg = st.policies(genes, pool, models, fam)
        calm = np.asarray(lg["sup"].calm)  # (P K, samples) 1 on the calm gait
        switches = np.abs(np.diff(calm, axis=1)).sum(1)
        for j in range(len(genes)):
            part = jax.tree.map(lambda a: np.asarray(a)[j * k:(j + 1) * k], m)
            extra = {"calm_share": float(calm[j * k:(j + 1) * k].mean()),
                     "switches_per_run": float(switches[j * k:(j + 1) * k].mean())}
            label = "evolved supervisor" if j == 0 else f"front member {j}"
            rows.append(_row(label, part, st.seconds, kinds, extra))
            per_world[label] = _per_world(part, st.seconds)
        singles = [r for r in rows if r["controller"].startswith("gait ")]
        labels = [r["controller"] for r in singles]
        od, of, pick = stats.oracle([per_world[c][0] for c in labels],
                                    [per_world[c][1] for c in labels])
        bound = {"controller": ORACLE, "distance_mm": float(od.mean()), "falls": int(of.sum()),
                 "worlds": int(k), **_by_kind(od, of, kinds), **stats.intervals(od, of),
                 "gaits_used": {labels[i]: int((pick == i).sum()) for i in np.unique(pick)}}
        fast_row, safe_row = stats.fastest_and_safest(singles)
        bound["single_gaits_paired"] = stats.compare_paired(
            od, of, per_world[fast_row["controller"]][0], per_world[safe_row["controller"]][1])
        for r in rows[-len(genes):]:  # the evolved supervisor and the front members
            r["single_gaits"] = v = stats.versus_single_gaits(r, singles)
            a, fastest, safest = (per_world[c] for c in (r["controller"], v["fastest"],
                                                         v["safest"]))
            r["single_gaits_paired"] = stats.compare_paired(a[0], a[1], fastest[0], safest[1])
        rows.append(bound)
        out[name] = rows
        log(name + " (95 % bootstrap intervals over the worlds in [ ])")
        for r in rows:
            log("  " + ", ".join(_shown(k, v) for k, v in r.items()
                                 if not isinstance(v, dict)))
        d = rows[-len(genes) - 1]["single_gaits"]
        log(f"  the evolved supervisor {'dominates' if d['dominates'] else 'does not dominate'}"
            f" the single gaits outside the intervals (fastest: {d['fastest']}, safest: "
            f"{d['safest']})")
        for who, r in (("the evolved supervisor", rows[-len(genes) - 1]), ("the bound", bound)):
            p = r["single_gaits_paired"]
            log(f"  {who}, paired over the worlds: distance {p['distance_gain_mm']:+.4g} mm "
                f"[{p['distance_gain_ci'][0]:+.4g}, {p['distance_gain_ci'][1]:+.4g}] against the "
                f"fastest, fall rate {p['fall_rate_change']:+.3g} "
                f"[{p['fall_rate_change_ci'][0]:+.3g}, {p['fall_rate_change_ci'][1]:+.3g}] "
                f"against the safest: {'dominates' if p['dominates'] else 'does not dominate'}")
    return out


def _shown(key, v) -> str:
    if isinstance(v, list):
        return f"{key} [{v[0]:.4g}, {v[1]:.4g}]"
    return f"{key} {v:.4g}" if isinstance(v, float) else f"{key} {v}"


def _row(name, m, seconds, kinds, extra=None):
    from mjx_gait.loop import switching
    row = switching.summary(name, m, seconds, extra)
    row.update(_by_kind(np.asarray(m.velocity) * seconds, np.asarray(m.fallen), kinds))
    row.update(stats.intervals(np.asarray(m.velocity) * seconds, np.asarray(m.fallen)))
    return row


def _by_kind(dist, fallen, kinds) -> dict:
    """{"by_kind": {kind: {distance_mm, falls}}} of per-world values ({} without kinds)."""
    if kinds is None:
        return {}
    return {"by_kind": {k: {"distance_mm": float(dist[kinds == k].mean()),
                            "falls": int(fallen[kinds == k].sum())}
                        for k in KINDS if np.any(kinds == k)}}




def alone(st: Study, pool, fam, models):
    """Each pool gait alone (a constant supervisor, in its own family) in every world of
    `models`: yields (pool index, family name, measures over the K worlds)."""
    from mjx_gait.loop import supervisors as sv
    k = len(models)
    for f, family in enumerate(st.families):
        idx = np.nonzero(fam == f)[0]
        if not len(idx):
            continue
        g = np.repeat(np.asarray(pool, np.float32)[idx], k, axis=0)
        opts = dataclasses.replace(st.opts, gait=family, families=())
        m, _ = st.run(sv.CONSTANT, g, sv.constant_params(g), list(models) * len(idx), opts)
        for j, i in enumerate(idx):
            yield int(i), family, jax.tree.map(lambda a: np.asarray(a)[j * k:(j + 1) * k], m)


def _per_world(m, seconds):
    return np.asarray(m.velocity, np.float64) * seconds, np.asarray(m.fallen, bool)


def pool_front(distance, fallen, kinds) -> np.ndarray:
    """Indices (sorted) of the gaits on the pool's own front: not dominated in (mean distance
    max, falls min) over all worlds, or over the worlds of one kind of floor.

    Args:
      distance, fallen: (G, K) each gait's distance (mm) and fall indicator per world.
      kinds: (K,) each world's kind.
    """
    distance, fallen, kinds = np.asarray(distance), np.asarray(fallen), np.asarray(kinds)
    keep = set()
    for mask in [np.ones(len(kinds), bool)] + [kinds == k for k in KINDS if np.any(kinds == k)]:
        d, f = distance[:, mask].mean(1), fallen[:, mask].sum(1)
        better = ((d[None] >= d[:, None]) & (f[None] <= f[:, None])
                  & ((d[None] > d[:, None]) | (f[None] < f[:, None])))  # [i, j]: j beats i
        keep |= set(np.nonzero(~better.any(1))[0].tolist())
    return np.array(sorted(keep), int)


def screen_pool(study: Study, pool, fam, count: int, log=print):
    """The pool cut to its own front (`pool_front`) on `count` screening worlds
    (SCREEN_SEED): returns (pool, pool_family, screen record: every gait's row and whether it
    was kept). A pool of one gait is refused (the supervisor needs two)."""
    models, info = study.models(SCREEN_SEED, count)
    dist = np.zeros((len(pool), count))
    fell = np.zeros((len(pool), count), bool)
    for i, _, part in alone(study, pool, fam, models):
        dist[i], fell[i] = _per_world(part, study.seconds)
    keep = pool_front(dist, fell, info["kind"])
    rows = [{"gait": i, "family": study.families[fam[i]], "genome": pool[i].tolist(),
             "distance_mm": float(dist[i].mean()), "falls": int(fell[i].sum()),
             "kept": bool(i in keep)} for i in range(len(pool))]
    log(f"screened the pool of {len(pool)} on {count} worlds: kept its own front, "
        + ", ".join(f"gait {r['gait']} ({r['family']}) {r['distance_mm']:.0f} mm, "
                    f"{r['falls']} falls" for r in rows if r["kept"]))
    if len(keep) < 2:
        raise ValueError(f"--screen-worlds: the pool's front on {count} screening worlds holds "
                         f"{len(keep)} gait; give more gaits or families")
    return pool[keep], fam[keep], rows
