"""The run CLI on several devices and several processes, as users launch it.

- 4 fake CPU devices with `physics.backend: auto` (MuJoCo C on a CPU): the generation step runs
  on one device (the host rollout already uses every core) and gives the 1-device result.
- 2 processes joined by `jax.distributed` (local coordinator, gloo CPU collectives, 2 fake
  devices each) run an MJX sweep whose results equal one process's.

Every case is a fresh `python -m mjx_gait.run` (the device count is fixed when JAX starts) with
a timeout, so a deadlock fails the test instead of hanging it.
"""

import csv
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SWEEP = [  # 3 weight vectors x population 5, 2 generations of 0.15 s gaits; the XML's paw
    # spheres (the fewest contacts: the fastest MJX compile; devices do not care about the model)
    "name=multi", "ga.population=5", "ga.elite=1", "ga.generations=2", "eval.seconds=0.15",
    "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1]]", "physics.paw=sphere",
]
TIMEOUT_S = 600


def _env(devices: int, **extra) -> dict:
    env = dict(os.environ)
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    env["JAX_PLATFORMS"] = "cpu"
    env.update(extra)
    return env


def _cmd(out: Path, backend: str) -> list[str]:
    cfg = out.parent / f"{out.name}.yaml"
    cfg.write_text("name: multi\n")  # the defaults; the sweep's size comes from --set
    cmd = [sys.executable, "-m", "mjx_gait.run", str(cfg), "--out", str(out), "--no-video"]
    for o in SWEEP + [f"physics.backend={backend}"]:
        cmd += ["--set", o]
    return cmd


def _results(run_dir: Path) -> np.ndarray:
    with open(run_dir / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == ["W1", "W2", "W3"]
    cols = ["fx", "vibration", "velocity", "wsm", "A_FL", "A_HL", "K_FL", "K_HL", "O_FL",
            "O_HL", "w_sw"]
    return np.array([[float(r[c]) for c in cols] for r in rows])


def _run(out: Path, backend: str, devices: int) -> np.ndarray:
    p = subprocess.run(_cmd(out, backend), capture_output=True, text=True, timeout=TIMEOUT_S,
                       env=_env(devices))
    assert p.returncode == 0, p.stderr[-3000:]
    return _results(out)


def test_mujoco_backend_on_four_devices_equals_one(tmp_path):
    one = _run(tmp_path / "one", "auto", 1)
    four = _run(tmp_path / "four", "auto", 4)
    # the same host rollout and the same GA on one device: the same numbers
    np.testing.assert_allclose(four, one, rtol=1e-6, atol=1e-6)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_processes_equal_one(tmp_path):
    port = _free_port()
    procs = []
    for pid in range(2):
        env = _env(2, JAX_COORDINATOR_ADDRESS=f"127.0.0.1:{port}", JAX_NUM_PROCESSES="2",
                   JAX_PROCESS_ID=str(pid))
        # both get the same --out, as the README says; only process 0 writes there
        procs.append(subprocess.Popen(_cmd(tmp_path / "multi", "mjx"), env=env, text=True,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE))
    try:
        outs = [p.communicate(timeout=TIMEOUT_S) for p in procs]
    finally:
        for p in procs:
            p.kill()
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    assert "4 cpu device(s) in 2 processes" in outs[0][1], outs[0][1][-2000:]
    multi = _results(tmp_path / "multi")
    single = _run(tmp_path / "single", "mjx", 1)
    # The batch is split 4 ways instead of run whole: float32 results may differ in the
    # last bits (XLA fuses per device count), far below 1e-3 over 0.15 s rollouts.
    np.testing.assert_allclose(multi, single, rtol=1e-3, atol=1e-3)
