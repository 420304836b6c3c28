"""Same seed, same results on 1, 2 or 4 devices with MJX (`physics.chunk`, issue 26).

One fresh process on 4 fake CPU devices (the device count is fixed when JAX starts:
XLA_FLAGS=--xla_force_host_platform_device_count=4; the `mjx_sweep` fixture of conftest.py)
runs, with the MJX backend and `physics.chunk: 8` (2 seeds x 3 weight vectors x population
5 = 30 gaits a generation: 4 chunks, the last one padded 30 -> 32):
  - the run CLI's main on all 4 devices (one chunk each), writing evaluated.npz (every gait of
    every generation), results.csv and checkpoint.npz;
  - then the same generations through `optimizer.ChunkedStep` on its first 2 devices (two
    chunks each) and on its first device only (all four chunks), as a process with 2 or 1
    devices runs them (the carry on the first device, chunk j on device j mod D).
Every evaluated objective and every leaf of the final carry (results.csv is written from it)
must be bitwise equal. Each device compiles the chunk program once (4 MJX compiles, shared
through the session's compilation cache by the 2- and 1-device passes). The same process also
checks how the one-program path (`physics.chunk: null`) splits a batch over 4 devices.
"""

import numpy as np
import pytest

from conftest import CHUNK_SWEEP


@pytest.mark.slow
@pytest.mark.parametrize("devices", [2, 1])
def test_mjx_results_bitwise_equal_on_any_device_count(mjx_sweep, devices):
    r = mjx_sweep["chunked"][str(devices)]
    assert r["num_devices_used"] == devices
    assert r["evaluated_equal"], r
    assert r["carry_equal"], r
    assert r["generations"] == 2 and r["gaits"] == 30
    # the gaits really were evaluated (not a constant stand-in): they differ from each other
    obj = mjx_sweep["evaluated"]
    assert obj.shape == (2, 2, 15, 3) and np.unique(obj[..., 1]).size > 10
    assert "chunks of 8 gaits" in mjx_sweep["log"] and "on 4 cpu device(s)" in mjx_sweep["log"]
    assert "physics.chunk=8" in CHUNK_SWEEP


@pytest.mark.slow
def test_one_program_path_splits_the_batch_over_four_devices(mjx_sweep):
    r = mjx_sweep["split"]
    assert r["num_shards"] == 4 and r["shard_shape"] == [8, 7] and r["padded"] == 32
    assert r["rows_per_device"] == [8] * 32 and r["doubled_ok"]


def test_chunk_layout_depends_on_the_batch_only():
    from mjx_gait.sim import parallel
    assert parallel.chunk_layout(30, 8) == (8, 4)
    assert parallel.chunk_layout(30, 64) == (30, 1)
    assert parallel.chunk_layout(1, 8) == (1, 1)
