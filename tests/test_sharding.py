"""Scale-out on fake CPU devices: the physics batch is split, results match one device.

Each case runs in a fresh process: the device count is fixed when JAX starts
(XLA_FLAGS=--xla_force_host_platform_device_count=N).
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

SCRIPT = r"""
import json, sys
import jax, jax.numpy as jnp, numpy as np
import mjx_gait
from mjx_gait import config as config_lib
from mjx_gait.opt import optimizer
from mjx_gait.sim import model, parallel
from mjx_gait.evaluate import make_evaluate_fn, make_timing
from mjx_gait.sim.parallel import evaluate_batch

# 2 seeds x 3 weight vectors x population 5 = 30 gaits: not a multiple of 4, so padded to 32
cfg = config_lib.apply_overrides({}, [
    "ga.population=5", "ga.elite=1", "seeds=2", "eval.seconds=0.15",
    "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1]]"])
timing = make_timing(cfg.eval.seconds, ramp_s=0.05, hold_s=0.0)
# the XML's paw spheres: the fewest contacts, the fastest MJX compile; sharding is model-blind
fn, params = make_evaluate_fn(timing, "mjx", model.PhysicsOptions(paw="sphere"))
params = parallel.replicate(params)
step = jax.jit(optimizer.make_generation_step(cfg, fn), out_shardings=parallel.replicated_sharding())
carry = optimizer.init_carry(cfg)
for g in range(2):
    carry, m = step(params, carry, optimizer.generation_key(cfg, g))
out = {"devices": jax.device_count(),
       "best_f": np.asarray(carry.best.fx).tolist(),
       "population": np.asarray(carry.state.population).tolist()}
sharding, padded = parallel.batch_layout(30)
out["padded"] = padded
if sharding is not None:
    flat = np.asarray(carry.state.population).reshape(-1, 7)
    # how evaluate_batch splits a batch, seen through a cheap stand-in for the physics: each
    # device gets 8 of the 32 rows (and reports how many it got)
    x = np.concatenate([flat, flat[: padded - len(flat)]])  # 32 rows: no padding inside
    toy = lambda p, g: (2.0 * g, jnp.full(g.shape[:1], g.shape[0]))  # noqa: E731
    doubled, rows = jax.jit(lambda g: evaluate_batch(toy, (), g))(x)
    out["shard_shape"] = list(doubled.sharding.shard_shape(doubled.shape))
    out["num_shards"] = len(doubled.sharding.device_set)
    out["rows_per_device"] = np.asarray(rows).tolist()
    out["doubled_ok"] = bool(np.allclose(np.asarray(doubled), 2.0 * x))
print(json.dumps(out))
"""


def _run(num_devices):
    env = dict(os.environ)
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={num_devices}"
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                       timeout=900, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def results():
    return _run(1), _run(4)


def test_physics_batch_is_split_over_four_devices(results):
    _, four = results
    assert four["devices"] == 4 and four["padded"] == 32
    assert four["num_shards"] == 4 and four["shard_shape"] == [8, 7]
    assert four["rows_per_device"] == [8] * 32 and four["doubled_ok"]


def test_four_devices_match_one(results):
    """Same seed -> same GA trajectory. Not bit-exact: XLA partitions and fuses the per-world
    computation differently per device count, so float32 results may differ in the last bits;
    over a 0.2 s rollout that stays far below 1e-3 relative."""
    one, four = results
    assert one["devices"] == 1 and one["padded"] == 30
    np.testing.assert_allclose(four["best_f"], one["best_f"], rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(four["population"], one["population"], rtol=1e-4, atol=1e-3)
