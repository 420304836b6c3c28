"""Same seed, same results on 1, 2 or 4 devices with MJX (`physics.chunk`, issue 26).

Each case is a fresh `python -m mjx_gait.run` on N fake CPU devices (the device count is fixed
when JAX starts: XLA_FLAGS=--xla_force_host_platform_device_count=N) with the MJX backend and
`physics.chunk: 8`: 2 seeds x 3 weight vectors x population 5 = 30 gaits a generation, so 4
chunks, the last one padded (30 -> 32); on 4 devices one chunk each, on 2 devices two each.
The evaluated objectives (every gait of every generation) and results.csv must be bitwise
equal. A cheap stand-in also checks how the one-program path (`physics.chunk: null`) splits a
batch over 4 devices.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

SWEEP = ["name=shard", "seed=5", "seeds=2", "ga.population=5", "ga.elite=1",
         "ga.generations=2", "eval.seconds=0.15", "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1]]",
         # the XML's paw spheres: the fewest contacts, the fastest MJX compile
         "physics.backend=mjx", "physics.paw=sphere", "physics.chunk=8"]

SPLIT = r"""
import json
import jax, jax.numpy as jnp, numpy as np
import mjx_gait
from mjx_gait.sim import parallel
x = np.arange(32 * 7, dtype=np.float32).reshape(32, 7)
toy = lambda p, g: (2.0 * g, jnp.full(g.shape[:1], g.shape[0]))  # noqa: E731
doubled, rows = jax.jit(lambda g: parallel.evaluate_batch(toy, (), g))(x)
print(json.dumps({"shard_shape": list(doubled.sharding.shard_shape(doubled.shape)),
                  "num_shards": len(doubled.sharding.device_set),
                  "rows_per_device": np.asarray(rows).tolist(),
                  "doubled_ok": bool(np.allclose(np.asarray(doubled), 2.0 * x)),
                  "padded": parallel.batch_layout(30)[1]}))
"""


def _env(devices: int) -> dict:
    env = dict(os.environ)
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    env["JAX_PLATFORMS"] = "cpu"
    return env


def _run(tmp_path, devices: int):
    out = tmp_path / f"d{devices}"
    cfg = tmp_path / "shard.yaml"
    cfg.write_text("name: shard\n")
    cmd = [sys.executable, "-m", "mjx_gait.run", str(cfg), "--out", str(out), "--no-video"]
    for o in SWEEP:
        cmd += ["--set", o]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=_env(devices))
    assert p.returncode == 0, p.stderr[-3000:]
    assert "chunks of 8 gaits" in p.stderr, p.stderr[-2000:]
    with np.load(out / "evaluated.npz") as z:
        evaluated = {k: z[k] for k in z.files}
    return evaluated, (out / "results.csv").read_bytes()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("shard")
    return {d: _run(tmp, d) for d in (1, 4, 2)}


@pytest.mark.parametrize("devices", [4, 2])
def test_mjx_results_bitwise_equal_on_any_device_count(runs, devices):
    one_eval, one_csv = runs[1]
    other_eval, other_csv = runs[devices]
    assert one_eval.keys() == other_eval.keys()
    for k in one_eval:
        assert one_eval[k].shape == other_eval[k].shape, k
        assert np.array_equal(one_eval[k], other_eval[k], equal_nan=True), (
            k, np.nanmax(np.abs(one_eval[k].astype(float) - other_eval[k].astype(float))))
    # the gaits really were evaluated (not a constant stand-in): they differ from each other
    obj = one_eval[next(k for k in one_eval if "objectives" in k)]
    assert obj.shape[-1] == 3 and np.unique(obj[..., 1]).size > 10
    assert one_csv == other_csv


def test_one_program_path_splits_the_batch_over_four_devices():
    p = subprocess.run([sys.executable, "-c", SPLIT], capture_output=True, text=True,
                       timeout=300, env=_env(4))
    assert p.returncode == 0, p.stderr[-3000:]
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["num_shards"] == 4 and r["shard_shape"] == [8, 7] and r["padded"] == 32
    assert r["rows_per_device"] == [8] * 32 and r["doubled_ok"]


def test_chunk_layout_depends_on_the_batch_only():
    from mjx_gait.sim import parallel
    assert parallel.chunk_layout(30, 8) == (8, 4)
    assert parallel.chunk_layout(30, 64) == (30, 1)
    assert parallel.chunk_layout(1, 8) == (1, 1)
