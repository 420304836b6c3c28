"""The optimiser CLI: config validation, one compiled generation, run directory, resume."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait import config as config_lib
from mjx_gait.opt import optimizer
from mjx_gait import run as run_lib
from mjx_gait.evaluate import make_evaluate_fn, make_timing

ROOT = Path(__file__).resolve().parent.parent
TINY = [  # 3 weight vectors x population 6, 0.3 s gaits: seconds per generation on this CPU
    "name=tiny", "ga.population=6", "ga.generations=4", "ga.elite=2", "eval.seconds=0.3",
    "physics.backend=mujoco", "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1]]",
]


def test_shipped_configs_are_valid():
    paper = config_lib.load(ROOT / "experiments" / "paper.yaml")
    assert paper.ga.population == 30 and paper.ga.generations == 50 and paper.ga.elite == 3
    assert paper.eval.seconds == 12 and paper.scalarize.weights == "auto"
    assert paper.weight_names() == [f"T{i}" for i in range(1, 20)]
    assert paper.scalarize.reference is None  # the registry's: the paper's F
    assert paper.scalarize.reference_for(paper.objectives) == (0.0, -150.0, -65.0)
    assert abs(paper.ga.mutation_prob - 1 / 7) < 1e-5 and paper.ga.crossover_prob == 0.9
    quick = config_lib.load(ROOT / "experiments" / "quick.yaml")
    assert len(quick.weight_matrix()) == 19


def test_set_overrides_reach_every_key():
    cfg = config_lib.load(ROOT / "experiments" / "paper.yaml", [
        "name=x", "seed=3", "ga.population=8", "ga.generations=2", "ga.elite=1",
        "ga.crossover_prob=0.5", "ga.mutation_prob=0.2", "ga.eta_c=5", "ga.eta_m=7",
        "eval.seconds=1.5", "scalarize.weights=[[0.5,0.5,0]]", "scalarize.reference=[0,-100,-60]",
    ])
    assert (cfg.name, cfg.seed, cfg.ga.population, cfg.ga.elite) == ("x", 3, 8, 1)
    assert cfg.eval.seconds == 1.5 and cfg.weight_matrix().shape == (1, 3)
    assert cfg.scalarize.reference == (0.0, -100.0, -60.0)


def test_set_reaches_any_depth_and_keeps_the_rest():
    cfg = config_lib.load("quick", ["eval.randomize.friction=[0.5,1]", "eval.worlds=2",
                                    "eval.randomize.roughness_mm=2"])
    assert cfg.eval.randomize.friction == (0.5, 1.0) and cfg.eval.randomize.roughness_mm == 2
    assert cfg.eval.worlds == 2 and cfg.eval.seconds == 4  # quick.yaml's, untouched
    raw = {"eval": {"randomize": {"mass_scale": [0.9, 1.1]}}, "ga": {"population": 8}}
    cfg = config_lib.apply_overrides(raw, ["eval.randomize.friction=[0.8,1.2]", "eval.worlds=2"])
    assert cfg.eval.randomize.mass_scale == (0.9, 1.1)  # a sibling of the override is kept
    assert raw["eval"]["randomize"] == {"mass_scale": [0.9, 1.1]}  # the caller's dict unchanged


BAD = [
    (["eval.randomize.friction=[2,1]"], "eval.randomize.friction"),
    (["eval.randomize.frict=[1,2]"], "eval.randomize.frict"),
    (["eval.seconds.x=1"], "eval.seconds"),
    (["eval..seconds=1"], "eval..seconds"),
    (["ga.populaton=30"], "ga.populaton"),
    (["bogus=1"], "bogus"),
    (["ga.population=thirty"], "ga.population"),
    (["ga.population=2.5"], "ga.population"),
    (["ga.elite=30"], "ga.elite"),
    (["scalarize.weights=[[0.5,0.6,-0.1]]"], "scalarize.weights[0]"),
    (["scalarize.weights=[[0.5,0.4,0]]"], "scalarize.weights[0]"),
    (["scalarize.weights=[[1,0]]"], "scalarize.weights[0]"),
    (["eval.seconds=0"], "eval.seconds"),
    (["eval.seconds=-3"], "eval.seconds"),
    (["ga.crossover_prob=1.5"], "ga.crossover_prob"),
    (["physics.backend=gpu"], "physics.backend"),
    (["physics.timestep_ms=2.5"], "physics.timestep_ms"),
    (["algorithm=nsga3"], "algorithm"),
    (["scalarize.nadir=[-1,0,0]"], "scalarize.nadir"),
    (["scalarize.normalized=yes please"], "scalarize.normalized"),
    (["physics.paw=boots"], "physics.paw"),
    (["physics.servo=stepper"], "physics.servo"),
    (["measure.wsm=all"], "measure.wsm"),
    (["measure.accelerometer=gyro"], "measure.accelerometer"),
    (["cpg.knee_lift=high"], "cpg.knee_lift"),
    (["cpg.knee_swing_deg=120"], "cpg.knee_swing_deg"),
    (["eval.seconds=1e9"], "eval.seconds"),
    (["eval.worlds=0"], "eval.worlds"),
    (["eval.worlds=4"], "eval.worlds"),  # nothing randomised: K identical worlds
    (["eval.randomize={friction: [1.2, 0.5]}"], "eval.randomize.friction"),
    (["eval.randomize={mass_scale: 1.1}"], "eval.randomize.mass_scale"),
    (["eval.randomize={roughness_mm: -1}"], "eval.randomize.roughness_mm"),
    (["eval.randomize={gravity: [9, 10]}"], "eval.randomize.gravity"),
    (["eval.aggregate=median"], "eval.aggregate"),
    (["eval.quantile=1.5"], "eval.quantile"),
    (["eval.fall_rule=most"], "eval.fall_rule"),
    (["eval.resample=never"], "eval.resample"),
]


def test_numbers_written_as_text_are_numbers():
    """YAML 1.1 reads 1e2 as a string; numeric keys accept it as the number it spells."""
    cfg = config_lib.apply_overrides({}, ["eval.seconds=1e2", "ga.population=3e1"])
    assert cfg.eval.seconds == 100.0 and cfg.ga.population == 30
    with pytest.raises(config_lib.ConfigError, match="eval.seconds: must be <= 600"):
        config_lib.apply_overrides({}, ["eval.seconds=1e9"])
    with pytest.raises(config_lib.ConfigError, match="ga.population: must be an integer"):
        config_lib.apply_overrides({}, ["ga.population=2.5e0"])


@pytest.mark.parametrize("overrides,key", BAD)
def test_bad_config_is_one_line_exit_2_and_creates_nothing(tmp_path, capsys, overrides, key):
    out = tmp_path / "out"
    args = [str(ROOT / "experiments" / "quick.yaml"), "--out", str(out)]
    for o in overrides:
        args += ["--set", o]
    assert run_lib.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err, err
    assert not out.exists()


def test_missing_and_malformed_files(tmp_path, capsys):
    assert run_lib.main([str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "nope.yaml" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("ga: {population: 30\n  generations: [\n")
    assert run_lib.main([str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "malformed YAML" in err
    assert not (tmp_path / "o").exists()


def test_out_into_non_empty_directory_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    assert run_lib.main([str(ROOT / "experiments" / "quick.yaml"), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "precious" and len(list(out.iterdir())) == 1


@pytest.fixture(scope="module")
def tiny():
    cfg = config_lib.apply_overrides({}, TINY)
    timing = make_timing(cfg.eval.seconds)
    fn, params = make_evaluate_fn(timing, "mujoco")
    return cfg, fn, params


@pytest.mark.slow
def test_generation_step_compiles_once_and_scans(tiny):
    cfg, fn, params = tiny
    step = optimizer.make_generation_step(cfg, fn)
    traced = chex.assert_max_traces(step, n=1)
    jitted = jax.jit(traced)
    carry = optimizer.init_carry(cfg)
    firsts = []
    for g in range(3):
        carry, m = jitted(params, carry, optimizer.generation_key(cfg, g))
        firsts.append(np.asarray(m["best_fx"]))
    # elitism: the best f(x) per weight vector never gets worse
    assert np.all(np.diff(np.stack(firsts), axis=0) <= 1e-6)
    # the same step inside lax.scan over generations gives the same result
    keys = jax.numpy.stack([optimizer.generation_key(cfg, g) for g in range(3)])
    scanned, ms = jax.lax.scan(lambda c, k: optimizer.make_generation_step(cfg, fn)(params, c, k),
                               optimizer.init_carry(cfg), keys)
    np.testing.assert_allclose(np.asarray(ms["best_fx"][-1]), firsts[-1], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(scanned.state.population),
                               np.asarray(carry.state.population), rtol=1e-5)


def _run_cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "mjx_gait.run", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _tiny_args(out, generations):
    args = [str(ROOT / "experiments" / "quick.yaml"), "--out", str(out), "--no-video"]
    for o in TINY + [f"ga.generations={generations}"]:
        args += ["--set", o]
    return args


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_run_directory_and_resume_after_kill_match_uninterrupted(tmp_path, capsys):
    """The Python API's run (progress callback, result object) and a killed-then-resumed CLI
    run of the same config write the same results."""
    gens = 6
    full = tmp_path / "full"
    cfg = config_lib.load(ROOT / "experiments" / "quick.yaml", TINY + [f"ga.generations={gens}"])
    calls = []
    result = run_lib.run(cfg, full, video=False, log=io.StringIO(),
                         progress_fn=lambda done, m: calls.append((done, m["best_fx"].copy())))
    assert [c[0] for c in calls] == list(range(1, gens + 1))
    assert np.all(np.diff(np.stack([c[1] for c in calls]), axis=0) <= 1e-6)  # elitism
    np.testing.assert_allclose(calls[-1][1], result.fx, rtol=1e-6)
    assert result.names == ["W1", "W2", "W3"] and result.objectives.shape == (3, 3)
    assert result.genomes_per_seed.shape == (1, 3, 7) and result.run_dir == full
    assert len(result.history) == gens * 3
    from mjx_gait.app import results
    for row, obj, fx, gen in zip(results.load_results(full), result.objectives, result.fx,
                                 result.genomes):  # the file says what the object holds
        np.testing.assert_allclose(row.objectives, obj, rtol=1e-5)
        np.testing.assert_allclose(row.fx, fx, rtol=1e-5)
        np.testing.assert_array_equal(row.genome, gen)
    for f in ("config.yaml", "run.json", "history.jsonl", "checkpoint.npz", "results.csv",
              "results.md", "convergence.png", "report.html"):
        assert (full / f).is_file(), f
    hist = [json.loads(x) for x in (full / "history.jsonl").read_text().splitlines()]
    assert len(hist) == gens * 3 and {h["name"] for h in hist} == {"W1", "W2", "W3"}
    rows = _rows(full / "results.csv")
    assert list(rows[0]) == ("name,w_a,w_v,w_wsm,vibration,velocity,wsm,fx,A_FL,A_HL,K_FL,"
                             "K_HL,O_FL,O_HL,w_sw").split(",")
    assert len(rows) == 3
    md = (full / "results.md").read_text()
    assert "## Hypervolume" in md
    hv = json.loads((full / "hypervolume.json").read_text())
    assert hv["evaluated_all"] >= hv["bests"] > 0  # all points dominate at least the bests' HV
    # the genomes in results.csv re-simulate to the objectives reported beside them
    from mjx_gait.evaluate import Evaluator
    genes = list(rows[0])[8:]
    x = np.array([[float(r[g]) for g in genes] for r in rows], np.float32)
    again = np.asarray(Evaluator(0.3, backend="mujoco")(x).objectives)
    reported = np.array([[float(r[k]) for k in ("vibration", "velocity", "wsm")] for r in rows])
    np.testing.assert_allclose(again, reported, rtol=1e-4, atol=1e-3)

    # kill a real run once it has checkpointed 2 generations, then resume it
    part = tmp_path / "part"
    p = _run_cli(_tiny_args(part, gens), start_new_session=True)
    deadline = time.time() + 600
    while time.time() < deadline:
        h = part / "history.jsonl"
        if h.exists() and len(h.read_text().splitlines()) >= 2 * 3:
            break
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    assert not (part / "results.csv").exists()
    # the resume, in this process (which compiled this config's step above), as the CLI's
    # --resume calls it: run() on the run's own config.yaml
    log = io.StringIO()
    run_lib.run(config_lib.load(part / "config.yaml"), part, resume=True, video=False, log=log)
    assert "resuming at generation" in log.getvalue()
    assert _rows(part / "results.csv") == rows
    assert (part / "history.jsonl").read_text().count("\n") == gens * 3
    # resuming the finished run says so in one line and rewrites nothing
    before = {f.name: f.stat().st_mtime_ns for f in part.iterdir()}
    capsys.readouterr()
    assert run_lib.main(["--resume", str(part)]) == 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "already finished" in err and "--rerender" in err
    assert {f.name: f.stat().st_mtime_ns for f in part.iterdir()} == before


@pytest.mark.slow
@pytest.mark.parametrize("extra", [["algorithm=nsga2"], ["scalarize.normalized=true"]])
def test_other_algorithms_run_and_improve(tiny, extra):
    _, fn, params = tiny
    cfg = config_lib.apply_overrides({}, TINY + extra)
    step = jax.jit(optimizer.make_generation_step(cfg, fn))
    carry = optimizer.init_carry(cfg)
    bests = []
    for g in range(3):
        carry, m = step(params, carry, optimizer.generation_key(cfg, g))
        bests.append(np.asarray(carry.best.fitness))
        assert m["evaluated_objectives"].shape[-1] == 3
    assert np.all(np.isfinite(bests[-1]))
    assert np.all(np.diff(np.stack(bests), axis=0) <= 1e-6)  # tracked bests never get worse
    # real improvement: the best after 3 generations beats the best of the random start on
    # most weight vectors (not guaranteed by the bookkeeping: it needs selection to work)
    assert np.sum(bests[-1] < bests[0] - 1e-6) >= 2, (bests[0], bests[-1])
    if cfg.algorithm == "nsga2":  # one population of P x W = 18 per seed
        assert carry.state.population.shape == (1, 18, 7)


@pytest.mark.slow
@pytest.mark.parametrize("extra", [
    ["algorithm=moead", "eval.seconds=1", "moead.neighbours=2", "moead.n_r=1"],
    ["algorithm=cmaes", "eval.seconds=1", "cmaes.sigma=0.25"]], ids=["moead", "cmaes"])
def test_other_algorithms_write_a_row_per_weight_vector_and_resume_identically(tmp_path, extra,
                                                                              capsys):
    """MOEA/D and CMA-ES through the CLI's main (in this process: the three runs share one
    compiled step): results.csv rows per weight vector, their settings in run.json, and a run
    resumed after 1 generation (ga.generations raised in its config.yaml) ends in the state of
    an unbroken 2-generation run."""
    algorithm = extra[0].split("=")[1]
    full, part = tmp_path / "full", tmp_path / "part"
    sets = sum((["--set", o] for o in extra), [])
    assert run_lib.main(_tiny_args(full, 2) + sets) == 0, capsys.readouterr().err[-3000:]
    rows = _rows(full / "results.csv")
    assert [r["name"] for r in rows] == ["W1", "W2", "W3"]
    assert all(np.isfinite(float(r["fx"])) for r in rows)
    info = json.loads((full / "run.json").read_text())
    assert info["algorithm"] == algorithm
    if algorithm == "moead":
        assert info["moead"]["neighbours_used"] == 2
        assert config_lib.load(full / "config.yaml").moead.n_r == 1
    else:
        assert info["cmaes"]["sigma"] == 0.25
    assert run_lib.main(_tiny_args(part, 1) + sets) == 0, capsys.readouterr().err[-3000:]
    cfg_text = (part / "config.yaml").read_text()
    assert "generations: 1\n" in cfg_text
    (part / "config.yaml").write_text(cfg_text.replace("generations: 1\n", "generations: 2\n"))
    log = io.StringIO()  # the CLI's --resume: run() on the run's own config.yaml
    run_lib.run(config_lib.load(part / "config.yaml"), part, resume=True, video=False, log=log)
    assert "resuming at generation 1" in log.getvalue()
    assert _rows(part / "results.csv") == rows
    with np.load(full / "checkpoint.npz") as a, np.load(part / "checkpoint.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])


def test_a_backend_that_returns_no_motion_is_an_error(tmp_path, monkeypatch, capsys):
    """Every gait exactly motionless (all objectives 0, all fallen) is no simulation: MuJoCo
    Warp on a GPU under an unsupported JAX returned that for batches > 1. The run stops at its
    first generation with one line and exit 1, before any result is written."""
    real = run_lib.make_evaluate_fn

    def no_motion(*args, **kwargs):
        fn, params = real(*args, **kwargs)

        def zero(*a):
            r = fn(*a)
            return r._replace(objectives=jnp.zeros_like(r.objectives),
                              details=r.details._replace(fallen=jnp.ones_like(r.details.fallen)))
        return zero, params

    monkeypatch.setattr(run_lib, "make_evaluate_fn", no_motion)
    monkeypatch.setattr(run_lib, "_COMPILED", {})
    out = tmp_path / "run"
    assert run_lib.main(["quick", "--out", str(out), "--no-video", "--set", "ga.population=4",
                         "--set", "ga.elite=1", "--set", "ga.generations=2", "--set",
                         "eval.seconds=0.1", "--set", "physics.backend=mujoco", "--set",
                         "scalarize.weights=[[0,1,0]]"]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error: physics.backend mujoco: all 4 gaits") and "motionless" in err
    assert not (out / "results.csv").exists() and not (out / "checkpoint.npz").exists()
    with pytest.raises(run_lib.NoMotion):  # and a standing robot is motion enough
        run_lib.check_motion({"evaluated_objectives": np.zeros((1, 2, 3)),
                              "evaluated_fallen": np.ones((1, 2), bool)}, "warp")
    run_lib.check_motion({"evaluated_objectives": np.array([[[0.0, 0.0, 57.8]]]),
                          "evaluated_fallen": np.zeros((1, 1), bool)}, "warp")
