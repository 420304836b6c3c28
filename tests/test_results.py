"""mjx_gait.load_run: a run directory back as a RunResult (arrays, records, per seed,
history, config, paths); the package's lazy public API."""

import json
import subprocess
import sys

import numpy as np
import pytest

import mjx_gait
from mjx_gait import config as config_lib
from mjx_gait.app import results, rundir


@pytest.fixture
def run_dir(tmp_path):
    """A run directory written by rundir's own writers: 2 weight vectors x 3 seeds."""
    cfg = config_lib.load("quick", ["name=t", "scalarize.weights=[[1,0,0],[0,0.5,0.5]]"])
    rng = np.random.default_rng(0)
    names, weights = cfg.weight_names(), cfg.weight_matrix()
    obj_s, fx_s = rng.uniform(1, 100, (3, 2, 3)), rng.uniform(0, 10, (3, 2))
    gen_s = rng.uniform(1, 50, (3, 2, 7)).astype(np.float32)
    best = np.argmin(fx_s, axis=0)
    rundir.write_config(tmp_path, cfg)
    results.write_results_csv(tmp_path, names, weights, obj_s[best, [0, 1]], fx_s[best, [0, 1]],
                             gen_s[best, [0, 1]])
    results.write_seed_results_csv(tmp_path, names, weights, obj_s, fx_s, gen_s, [0, 1, 2])
    rundir.start_history(tmp_path)
    rundir.append_history(tmp_path, [{"generation": 0, "name": n, "best_f": 1.0} for n in names])
    rundir.write_hypervolume(tmp_path, {"bests": 12.5})
    return tmp_path, names, obj_s, fx_s, gen_s, best


def test_load_run_reads_back_what_was_written(run_dir):
    path, names, obj_s, fx_s, gen_s, best = run_dir
    res = mjx_gait.load_run(path)
    assert isinstance(res, mjx_gait.RunResult) and res.names == names
    np.testing.assert_allclose(res.objectives, obj_s[best, [0, 1]], rtol=1e-5)
    np.testing.assert_allclose(res.fx_per_seed, fx_s, rtol=1e-5)
    np.testing.assert_array_equal(res.genomes_per_seed, gen_s)  # genes round-trip exactly
    assert res.objectives_per_seed.shape == (3, 2, 3)
    assert res.config.name == "t" and res.hypervolume == {"bests": 12.5}
    assert [h["name"] for h in res.history] == names
    assert {"results.csv", "config.yaml", "history.jsonl"} <= set(res.paths)
    assert [r.name for r in res.rows] == names
    rec = res.to_records()
    assert rec[1]["name"] == names[1] and rec[1]["w_v"] == 0.5
    assert rec[0]["velocity"] == pytest.approx(obj_s[best[0], 0, 1], rel=1e-5)
    arr = res.to_arrays()
    np.testing.assert_array_equal(arr["A_FL"], res.genomes[:, 0])
    assert json.dumps(rec)  # plain floats and strings


def test_load_run_of_a_non_run_is_one_line(tmp_path):
    with pytest.raises(rundir.RunDirError, match="no results.csv"):
        mjx_gait.load_run(tmp_path)


@pytest.mark.slow
def test_import_mjx_gait_is_lazy():
    code = ("import sys, mjx_gait\n"
            "assert 'jax' not in sys.modules, 'import mjx_gait imported jax'\n"
            "assert {'load_run', 'run', 'evaluate', 'Config', 'load_config'} <= set(dir(mjx_gait))\n"
            "assert callable(mjx_gait.load_run) and callable(mjx_gait.run.run)\n"
            "assert mjx_gait.evaluate.evaluate and mjx_gait.load_config('quick').name == 'quick'\n"
            "from jax._src import xla_bridge\n"
            "assert not xla_bridge._backends, 'a JAX backend started'\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        mjx_gait.nope
