"""The optimiser's command line: the paper's GA on Tchebycheff weight vectors, one compiled call
per generation.

    python -m mjx_gait.run experiments/paper.yaml [--out DIR] [--set key=value ...]
    python -m mjx_gait.run --resume runs/paper-20261214-120000

One generation = ask (tournament, SBX, polynomial mutation, clip, repair) for every seed x weight
vector, one flat batch of S x W x P genomes through the physics, Tchebycheff fitness per weight
vector, tell (elitism). `generation_step(carry, key) -> (carry, metrics)` is pure and jitted
once; this module's Python loop does progress, logging and checkpoints.

Run directory: config.yaml (resolved), run.json (backend, device, versions), history.jsonl,
checkpoint.npz (after every generation, atomic), results.csv, results_seeds.csv, results.md,
fig2a/2b/2c/3.png, convergence.png, report.html (+ videos/ unless --no-video).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_gait import config as config_lib
from mjx_gait import ga, genome, normalize, nsga2, physics, scalarize, worlds
from mjx_gait.evaluate import batch_layout, evaluate_batch, make_evaluate_fn, make_timing


class Best(NamedTuple):
    """Best individual found so far per (seed, weight vector)."""

    fitness: jax.Array  # (S, W) effective fitness
    raw: jax.Array  # (S, W) Tchebycheff value f(x)
    genome: jax.Array  # (S, W, 7)
    objectives: jax.Array  # (S, W, 3) vibration g, velocity mm/s, wsm mm
    # randomised worlds only (eval.randomize), else None (no leaves: checkpoints unchanged):
    # (S, W, 7) the best's spread over its worlds: std (3), worst (3), fall rate
    spread: jax.Array | None = None


class Carry(NamedTuple):
    ga: ga.GAState  # fields with leading (S, W)
    best: Best


def _empty_best(num_s: int, num_w: int, spread: bool = False) -> Best:
    return Best(
        fitness=jnp.full((num_s, num_w), jnp.inf, jnp.float32),
        raw=jnp.full((num_s, num_w), jnp.nan, jnp.float32),
        genome=jnp.zeros((num_s, num_w, genome.NUM_GENES), jnp.float32),
        objectives=jnp.full((num_s, num_w, 3), jnp.nan, jnp.float32),
        spread=jnp.full((num_s, num_w, 7), jnp.nan, jnp.float32) if spread else None,
    )


def init_carry(cfg: config_lib.Config) -> Carry:
    """The optimiser state of every (seed, weight vector) run, from `cfg.seed`.

    For `algorithm: nsga2` the `ga` field is an `nsga2.NSGA2State` with leading axis S and
    population ga.population x W.
    """
    num_s, num_w = cfg.seeds, len(cfg.weight_matrix())
    key = jax.random.fold_in(jax.random.key(cfg.seed), 0)
    if cfg.algorithm == "nsga2":
        return Carry(nsga2.init_carry(key, num_s, cfg.ga.population * num_w),
                     _empty_best(num_s, num_w))
    keys = jax.random.split(key, num_s * num_w)
    state = jax.vmap(lambda k: ga.init(k, cfg.ga.population))(keys)
    state = jax.tree.map(lambda a: a.reshape((num_s, num_w) + a.shape[1:]), state)
    return Carry(state, _empty_best(num_s, num_w, cfg.world_spec().active))


def generation_key(cfg: config_lib.Config, generation: int) -> jax.Array:
    """The key of one generation: a pure function of the seed, so a resumed run is identical."""
    return jax.random.fold_in(jax.random.key(cfg.seed), 1 + generation)


def make_fitness(cfg: config_lib.Config):
    """`fitness(objectives (..., 3), weights (..., 3)) -> (...)`, the scalar the GA minimises.

    The paper's Tchebycheff to `scalarize.reference`, or with `scalarize.normalized` the
    normalised one on the fixed `scalarize.ideal` / `scalarize.nadir`.
    """
    if cfg.scalarize.normalized:
        ideal = jnp.asarray(cfg.scalarize.ideal, jnp.float32)
        nadir = jnp.asarray(cfg.scalarize.nadir, jnp.float32)
        return lambda obj, w: normalize.normalized_tchebycheff(obj, w, ideal, nadir)
    reference = jnp.asarray(cfg.scalarize.reference, jnp.float32)
    return lambda obj, w: scalarize.tchebycheff(obj, w, reference)


def update_best(best: Best, f, fallen, children, obj, spread=None):
    """Keeps, per (seed, weight vector), the best of `best` and this generation's gaits.

    f, fallen: (S, W, P); children: (S, W, P, 7); obj: (S, W, P, 3); spread: (S, W, P, 7) or
    None (randomised worlds: std, worst, fall rate over the worlds).
    Returns the new Best and the generation's metrics.
    """
    eff = ga.effective_fitness(f, fallen)
    i = jnp.argmin(eff, axis=-1)
    pick = lambda a: jnp.take_along_axis(  # noqa: E731
        a, i.reshape(i.shape + (1,) * (a.ndim - 2)), axis=2).squeeze(2)
    gen_eff = jnp.min(eff, axis=-1)
    better = gen_eff < best.fitness
    best = Best(
        fitness=jnp.where(better, gen_eff, best.fitness),
        raw=jnp.where(better, pick(f[..., None])[..., 0], best.raw),
        genome=jnp.where(better[..., None], pick(children), best.genome),
        objectives=jnp.where(better[..., None], pick(obj), best.objectives),
        spread=None if spread is None else jnp.where(better[..., None], pick(spread),
                                                     best.spread),
    )
    ok = ~fallen & jnp.isfinite(f)
    metrics = {
        "best_f": best.raw,  # (S, W)
        "best_objectives": best.objectives,  # (S, W, 3)
        "mean_f": jnp.sum(jnp.where(ok, f, 0.0), -1) / jnp.maximum(jnp.sum(ok, -1), 1),
        "fallen_share": jnp.mean(fallen, -1),
    }
    return best, metrics


def make_generation_step(cfg: config_lib.Config, evaluate_fn, shard: bool = True):
    """`step(eval_params, carry, key) -> (carry, metrics)`, pure and jittable.

    Args:
      cfg: the run's configuration (static sizes, hyper-parameters, weights, algorithm).
      evaluate_fn: `fn(params, genomes (N, 7)) -> EvalResult` from `make_evaluate_fn`.
      shard: split the flat physics batch over all devices (`evaluate_batch`). The GA state
        (a few kB) stays replicated: every device runs the same ask/tell on it, so only the
        physics, which is >99 % of the work, is divided.

    Metrics: best_f, best_objectives (S, W, ...), mean_f, fallen_share (S, W), and every
    gait evaluated this generation: evaluated_objectives (S, M, 3), evaluated_fallen (S, M).
    """
    weights = jnp.asarray(cfg.weight_matrix())  # (W, 3)
    fitness = make_fitness(cfg)
    params = ga.GAParams(cfg.ga.crossover_prob, cfg.ga.mutation_prob, cfg.ga.eta_c, cfg.ga.eta_m)
    if cfg.algorithm == "nsga2":
        return _make_nsga2_step(cfg, evaluate_fn, shard, weights, fitness, params)
    elite = cfg.ga.elite
    over_runs = lambda f: jax.vmap(jax.vmap(f))  # noqa: E731  maps over (S, W)
    spec = cfg.world_spec()

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        num_s, num_w, num_p = state.fitness.shape
        keys = jax.random.split(key, num_s * num_w).reshape(num_s, num_w)
        children = over_runs(lambda k, s: ga.ask(k, s, params))(keys, state)  # (S, W, P, 7)
        # randomised worlds: the same K for every genome, a pure function of (seed, generation)
        wkey = worlds.world_key(cfg.seed, key, spec.resample) if spec.active else None
        res = evaluate_batch(evaluate_fn, eval_params, children.reshape(-1, genome.NUM_GENES),
                             shard, world_key=wkey)
        obj = res.objectives.reshape(num_s, num_w, num_p, 3)
        fallen = res.details.fallen.reshape(num_s, num_w, num_p)
        spread = None if res.spread is None else jnp.concatenate(
            [res.spread.std, res.spread.worst, res.spread.fall_rate[:, None]], -1
        ).reshape(num_s, num_w, num_p, 7)
        f = fitness(obj, weights[None, :, None, :])  # (S, W, P)
        state = over_runs(lambda s, c, fi, fa: ga.tell(s, c, fi, elite, fa))(
            state, children, f, fallen)
        best, metrics = update_best(best, f, fallen, children, obj, spread)
        metrics["evaluated_objectives"] = obj.reshape(num_s, -1, 3)
        metrics["evaluated_fallen"] = fallen.reshape(num_s, -1)
        return Carry(state, best), metrics

    return step


def _make_nsga2_step(cfg, evaluate_fn, shard, weights, fitness, params):
    """NSGA-II per seed (population ga.population x W); each weight vector's best is tracked
    over everything evaluated, so results.csv has the same rows as for the paper's GA."""
    inner = nsga2.make_nsga2_step(evaluate_fn, params, shard=shard)
    num_w = weights.shape[0]

    def step(eval_params, carry: Carry, key: jax.Array):
        state, best = carry
        state, m = inner(eval_params, state, key)
        obj, fallen = m["children_objectives"], m["children_fallen"]  # (S, P, 3), (S, P)
        num_s, num_p = fallen.shape
        f = fitness(obj[:, None], weights[None, :, None, :])  # (S, W, P)
        wide = lambda a: jnp.broadcast_to(a[:, None], (num_s, num_w) + a.shape[1:])  # noqa: E731
        best, metrics = update_best(best, f, wide(fallen), wide(m["children"]), wide(obj))
        metrics["evaluated_objectives"] = obj
        metrics["evaluated_fallen"] = fallen
        return Carry(state, best), metrics

    return step


# --- checkpoints -------------------------------------------------------------------------------

def save_checkpoint(run_dir: Path, carry: Carry, generations_done: int) -> None:
    """Atomic: write a temp file in the run directory, then rename over the old checkpoint."""
    leaves = jax.tree.leaves(carry)
    arrays = {f"a{i}": np.asarray(x) for i, x in enumerate(leaves)}
    tmp = run_dir / "checkpoint.tmp.npz"
    with open(tmp, "wb") as fh:
        np.savez(fh, generations_done=generations_done, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, run_dir / "checkpoint.npz")


def load_checkpoint(run_dir: Path, template: Carry) -> tuple[Carry, int]:
    with np.load(run_dir / "checkpoint.npz") as z:
        leaves, treedef = jax.tree.flatten(template)
        if len([k for k in z.files if k.startswith("a")]) != len(leaves):
            raise config_lib.ConfigError(f"{run_dir}/checkpoint.npz: does not match the config")
        new = []
        for i, t in enumerate(leaves):
            a = z[f"a{i}"]
            if a.shape != t.shape:
                raise config_lib.ConfigError(
                    f"{run_dir}/checkpoint.npz: array {i} has shape {a.shape}, config needs "
                    f"{t.shape}")
            new.append(jnp.asarray(a, t.dtype))
        return jax.tree.unflatten(treedef, new), int(z["generations_done"])


# --- progress ----------------------------------------------------------------------------------

def _fmt_time(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60:02d}:{s % 60:02d}"


class Progress:
    """A one-line progress bar on stderr: generation, elapsed, ETA, the best f of a few Ts."""

    def __init__(self, total: int, done: int, names: list[str], stream=sys.stderr):
        self.total, self.start_done, self.names, self.stream = total, done, names, stream
        self.t0 = time.perf_counter()
        self.tty = stream.isatty()
        shown = [n for n in ("T1", "T2", "T3") if n in names]
        self.shown = shown or names[:3]

    def update(self, done: int, best_f: np.ndarray) -> None:
        elapsed = time.perf_counter() - self.t0
        rate = elapsed / max(done - self.start_done, 1)
        eta = rate * (self.total - done)
        width = 24
        fill = int(width * done / self.total)
        bests = " ".join(f"{n} {best_f[self.names.index(n)]:.4g}" for n in self.shown)
        line = (f"gen {done:>3d}/{self.total} [{'#' * fill}{'.' * (width - fill)}] "
                f"{_fmt_time(elapsed)} elapsed, ETA {_fmt_time(eta)} | best f: {bests}")
        end = "" if self.tty and done < self.total else "\n"
        self.stream.write(("\r" if self.tty else "") + line + end)
        self.stream.flush()


# --- the run -----------------------------------------------------------------------------------

def _default_out(name: str) -> Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path("runs") / f"{name}-{stamp}"
    i = 1
    while out.exists():
        i += 1
        out = Path("runs") / f"{name}-{stamp}-{i}"
    return out


def best_over_seeds(carry: Carry):
    """Per weight vector, the seed whose best individual has the lowest effective fitness."""
    best = jax.tree.map(np.asarray, carry.best)
    s = np.argmin(best.fitness, axis=0)  # (W,)
    w = np.arange(best.fitness.shape[1])
    return best.objectives[s, w], best.raw[s, w], best.genome[s, w]


def save_evaluated(run_dir: Path, objectives: list, fallen: list) -> None:
    """Every gait evaluated so far: evaluated.npz with objectives (G, S, M, 3) and fallen
    (G, S, M), rewritten atomically after each generation (beside the checkpoint)."""
    tmp = run_dir / "evaluated.tmp.npz"
    with open(tmp, "wb") as fh:
        np.savez(fh, objectives=np.stack(objectives), fallen=np.stack(fallen))
    os.replace(tmp, run_dir / "evaluated.npz")


def load_evaluated(run_dir: Path, done: int) -> tuple[list, list]:
    path = run_dir / "evaluated.npz"
    if not path.exists() or done == 0:
        return [], []
    with np.load(path) as z:
        return list(z["objectives"][:done]), list(z["fallen"][:done])


def hypervolume_summary(cfg: config_lib.Config, carry: Carry, run_dir: Path) -> dict:
    """Exact hypervolume (moocore) of the W bests and of every evaluated gait, in the
    minimised space m = (f_a, -f_v, -f_wsm) against `hypervolume.HV_REFERENCE`."""
    from mjx_gait import hypervolume

    best = jax.tree.map(np.asarray, carry.best)
    obj, _, _ = best_over_seeds(carry)
    fell = np.min(best.fitness, axis=0) >= ga.FALL_PENALTY
    out = {"reference": [float(v) for v in hypervolume.HV_REFERENCE],
           "bests": hypervolume.gait_hypervolume(obj, fell)}
    path = run_dir / "evaluated.npz"
    if path.exists():
        with np.load(path) as z:
            allo, allf = z["objectives"], z["fallen"]  # (G, S, M, 3), (G, S, M)
        per_seed = [hypervolume.gait_hypervolume(allo[:, s].reshape(-1, 3),
                                                 allf[:, s].reshape(-1))
                    for s in range(allo.shape[1])]
        out["evaluated_per_seed"] = per_seed
        out["evaluated_all"] = hypervolume.gait_hypervolume(allo.reshape(-1, 3),
                                                            allf.reshape(-1))
    return out


def _append_hypervolume(run_dir: Path, hv: dict) -> None:
    ref = ", ".join(f"{v:g}" for v in hv["reference"])
    lines = ["", "## Hypervolume", "",
             "Exact 3-D hypervolume (moocore) of non-dominated sets in the minimised space "
             f"m = (vibration g, -velocity mm/s, -WSM mm), reference point ({ref}); fallen gaits "
             "excluded.", "",
             f"- the best gait of each weight vector: {hv['bests']:.1f}"]
    if "evaluated_all" in hv:
        per = np.asarray(hv["evaluated_per_seed"])
        spread = f" (per seed {per.mean():.1f} ± {per.std(ddof=1):.1f})" if len(per) > 1 else ""
        lines.append(f"- every gait evaluated: {hv['evaluated_all']:.1f}{spread}")
    with open(run_dir / "results.md", "a") as fh:
        fh.write("\n".join(lines) + "\n")


def write_outputs(run_dir: Path, cfg: config_lib.Config, carry: Carry, video: bool = True,
                  log=sys.stderr) -> None:
    from mjx_gait import report

    names, weights = cfg.weight_names(), cfg.weight_matrix()
    ref = np.asarray(cfg.scalarize.reference)
    obj, fx, gen = best_over_seeds(carry)
    best = jax.tree.map(np.asarray, carry.best)
    spread = None
    if best.spread is not None:  # the chosen seed's spread over the worlds (S, W, 7) -> (W, 7)
        spread = best.spread[np.argmin(best.fitness, axis=0), np.arange(len(names))]
    report.write_results(run_dir, names, weights, obj, fx, gen, ref, spread=spread)
    report.write_seed_results(run_dir, names, weights, best.objectives, best.raw, best.genome)
    report.plot_figures(run_dir, names, obj, best.objectives)
    hist = [json.loads(line) for line in (run_dir / "history.jsonl").read_text().splitlines()]
    report.plot_convergence(run_dir, hist)
    hv = hypervolume_summary(cfg, carry, run_dir)
    (run_dir / "hypervolume.json").write_text(json.dumps(hv, indent=2) + "\n")
    _append_hypervolume(run_dir, hv)
    report.write_html(run_dir, video=video, log=log)


def run(cfg: config_lib.Config, run_dir: Path, resume: bool = False, log=sys.stderr,
        video: bool = True) -> Carry:
    """Runs (or resumes) the GA in `run_dir`; returns the final carry.

    `video`: render a short clip of every weight vector's best gait into report.html.
    """
    backend = physics.resolve_backend(cfg.physics.backend)
    options = cfg.physics_options()
    timing = make_timing(cfg.eval.seconds, options)
    evaluate_fn, eval_params = make_evaluate_fn(timing, backend, options, cfg.physics.unroll,
                                                cfg.eval_options(), worlds=cfg.world_spec())
    # MJX: the physics batch is split over every device, the carry replicated. MuJoCo C runs
    # on the host's threads (all cores already), so its generation step runs on one device:
    # compiled for several, every device would call the host rollout, which serialises them
    # and times out XLA's cross-device rendezvous.
    shard = backend == "mjx"
    if shard:
        eval_params = replicate(eval_params)
    step = jax.jit(make_generation_step(cfg, evaluate_fn, shard=shard),
                   out_shardings=_replicated() if shard else None)
    names = cfg.weight_names()

    carry = init_carry(cfg)
    done = 0
    if resume and (run_dir / "checkpoint.npz").exists():
        carry, done = load_checkpoint(run_dir, carry)
    if shard:
        carry = replicate(carry)
    evaluated, evaluated_fallen = load_evaluated(run_dir, done)
    if done:
        # history lines past the checkpoint (a kill between the two writes) are dropped
        hist_path = run_dir / "history.jsonl"
        if hist_path.exists():
            keep = [ln for ln in hist_path.read_text().splitlines()
                    if ln and json.loads(ln)["generation"] < done]
            hist_path.write_text("".join(ln + "\n" for ln in keep))
    else:
        (run_dir / "config.yaml").write_text(config_lib.dump(cfg))
        info = {
            "algorithm": cfg.algorithm,
            "backend": backend,
            "device": str(jax.devices()[0].device_kind),
            "platform": jax.default_backend(),
            "num_devices": jax.device_count(),
            "timestep_s": timing.timestep_s,
            "physics_steps_per_eval": timing.num_steps,
            "batch": cfg.seeds * len(names) * cfg.ga.population,
            "model": {"paw": options.paw, "servo": options.servo, "contact": options.contact},
            "measure": {"wsm": cfg.measure.wsm, "accelerometer": cfg.measure.accelerometer},
            "cpg": {"knee_lift": cfg.cpg.knee_lift, "knee_swing_deg": cfg.cpg.knee_swing_deg},
            "mujoco": mujoco.__version__,
            "jax": jax.__version__,
            "started": datetime.datetime.now().isoformat(timespec="seconds"),
        }
        (run_dir / "run.json").write_text(json.dumps(info, indent=2) + "\n")
        (run_dir / "history.jsonl").write_text("")

    total = cfg.ga.generations
    print(f"{run_dir}: {cfg.algorithm}, {len(names)} weight vectors x {cfg.seeds} seed(s) x "
          f"{cfg.ga.population} = {cfg.seeds * len(names) * cfg.ga.population} gaits a "
          f"generation, {total} generations, {cfg.eval.seconds:g} s each, backend {backend} on "
          f"{jax.device_count()} {jax.default_backend()} device(s)"
          + (f" in {jax.process_count()} processes" if jax.process_count() > 1 else "")
          + (f", resuming at generation {done}" if done else ""),
          file=log)
    keys = lambda g: replicate(generation_key(cfg, g)) if shard else generation_key(cfg, g)  # noqa: E731
    t_compile = time.perf_counter()
    step = step.lower(eval_params, carry, keys(done)).compile()  # one shape: compile once
    compile_s = time.perf_counter() - t_compile
    print(f"{run_dir}: generation step compiled in {compile_s:.1f} s", file=log)
    if jax.process_count() > 1:  # hosts compile at their own pace; run the first step together
        _barrier("mjx_gait-compiled")
    progress = Progress(total, done, names, stream=log)
    t_gen = time.perf_counter()
    for g in range(done, total):
        carry, metrics = step(eval_params, carry, keys(g))
        m = jax.tree.map(np.asarray, metrics)
        now = time.perf_counter()
        s_best = np.argmin(np.asarray(carry.best.fitness), axis=0)
        w_idx = np.arange(len(names))
        with open(run_dir / "history.jsonl", "a") as fh:
            for w, name in enumerate(names):
                s = s_best[w]
                o = m["best_objectives"][s, w]
                fh.write(json.dumps({
                    "generation": g, "name": name,
                    "best_f": float(m["best_f"][s, w]),
                    "mean_f": float(np.mean(m["mean_f"][:, w])),
                    "vibration": float(o[0]), "velocity": float(o[1]), "wsm": float(o[2]),
                    "fallen_share": float(np.mean(m["fallen_share"][:, w])),
                    "seconds": round(now - t_gen, 3),
                }) + "\n")
        t_gen = now
        evaluated.append(m["evaluated_objectives"])
        evaluated_fallen.append(m["evaluated_fallen"])
        save_evaluated(run_dir, evaluated, evaluated_fallen)
        save_checkpoint(run_dir, carry, g + 1)
        progress.update(g + 1, m["best_f"][s_best, w_idx])
    write_outputs(run_dir, cfg, carry, video=video, log=log)
    print(f"{run_dir}: results.csv, results.md, plots, report.html written", file=log)
    return carry


def _replicated():
    """Replicated outputs, so every process can read the (small) carry and metrics."""
    if jax.device_count() == 1:
        return None
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())


def replicate(tree):
    """Places a pytree (e.g. the MJX model, the GA carry) on every device, of every process
    (each process holds the same values); unchanged on one device."""
    sharding = _replicated()
    if sharding is None:
        return tree

    def put(a):
        if isinstance(a, jax.Array) and jax.dtypes.issubdtype(a.dtype, jax.dtypes.prng_key):
            return jax.random.wrap_key_data(put(jax.random.key_data(a)),
                                            impl=jax.random.key_impl(a))
        host = np.asarray(a)
        return jax.make_array_from_callback(host.shape, sharding, lambda idx: host[idx])

    return jax.tree.map(put, tree)


def _barrier(name: str, timeout_s: float = 3600.0) -> None:
    """Waits until every process reaches `name`, through the coordination service (not a
    device collective, whose CPU rendezvous times out after 30 s while a host still compiles)."""
    from jax._src import distributed  # the client jax.distributed.initialize() made

    distributed.global_state.client.wait_at_barrier(name, int(timeout_s * 1e3))


def maybe_init_distributed() -> None:
    """Multi-host: `jax.distributed.initialize()` when the coordinator settings are present.

    Set JAX_COORDINATOR_ADDRESS (host:port of process 0), JAX_NUM_PROCESSES and
    JAX_PROCESS_ID on every host (or run under SLURM / Open MPI, which JAX detects itself when
    JAX_COORDINATOR_ADDRESS is set).
    """
    addr = os.environ.get("JAX_COORDINATOR_ADDRESS")
    if not addr:
        return
    kw = {"coordinator_address": addr}
    if "JAX_NUM_PROCESSES" in os.environ:
        kw["num_processes"] = int(os.environ["JAX_NUM_PROCESSES"])
    if "JAX_PROCESS_ID" in os.environ:
        kw["process_id"] = int(os.environ["JAX_PROCESS_ID"])
    jax.distributed.initialize(**kw)


def _enable_compilation_cache() -> None:
    cache = Path(os.environ.get("MJX_GAIT_CACHE", Path.home() / ".cache" / "mjx_gait" / "jax"))
    try:
        cache.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(cache))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 2.0)
    except OSError:
        pass


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m mjx_gait.run",
        description="Optimise the ERS-7 crawl gait with the paper's GA on Tchebycheff weights.")
    p.add_argument("config", nargs="?", help="YAML config (e.g. experiments/paper.yaml)")
    p.add_argument("--out", help="run directory (default runs/<name>-<timestamp>)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, value parsed as YAML (e.g. ga.generations=5)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    p.add_argument("--no-video", action="store_true",
                   help="skip rendering the gait clips of report.html")
    args = p.parse_args(argv)
    try:
        if args.resume:
            run_dir = Path(args.resume)
            if args.config or args.out:
                raise config_lib.ConfigError("--resume DIR: give no CONFIG or --out with it")
            if not (run_dir / "config.yaml").is_file():
                raise config_lib.ConfigError(f"{run_dir}: no config.yaml: not a run directory")
            cfg = config_lib.load(run_dir / "config.yaml", args.overrides)
            if args.overrides:
                raise config_lib.ConfigError("--set: a resumed run keeps its config")
        else:
            if not args.config:
                raise config_lib.ConfigError("CONFIG: a config file is required (or --resume)")
            cfg = config_lib.load(args.config, args.overrides)
            run_dir = Path(args.out) if args.out else _default_out(cfg.name)
            if run_dir.exists() and (not run_dir.is_dir() or any(run_dir.iterdir())):
                raise config_lib.ConfigError(
                    f"--out {run_dir}: exists and is not empty (use --resume {run_dir})")
    except config_lib.ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    maybe_init_distributed()
    if jax.process_index() != 0:  # one writer: other hosts compute, process 0 writes files
        run_dir = Path(os.environ.get("TMPDIR", "/tmp")) / f"mjx_gait-{os.getpid()}"
    run_dir.mkdir(parents=True, exist_ok=True)
    _enable_compilation_cache()
    run(cfg, run_dir, resume=bool(args.resume), video=not args.no_video)
    return 0


if __name__ == "__main__":
    sys.exit(main())
