"""A run's results re-evaluated where the run scored them give the run's numbers bit for bit
(mjx_gait.app.reproduce), and replay says so."""

import csv
import io

import numpy as np
import pytest

from mjx_gait import config, replay
from mjx_gait import run as run_lib
from mjx_gait.app import reproduce, rundir, trajectory
from mjx_gait.opt import optimizer

# 3 weight vectors x population 6 = 18 gaits in chunks of 8 (the last padded): rows at the
# start, the middle and the tail of a chunk, where XLA's CPU code differs.
TINY = ["name=tiny", "ga.population=6", "ga.generations=3", "ga.elite=2", "eval.seconds=0.3",
        "physics.backend=mujoco", "physics.chunk=8",
        "scalarize.weights=[[1,0,0],[0,1,0],[0,0,1]]"]
WORLDS = ["algorithm=nsga2", "eval.worlds=2", "eval.randomize.friction=[0.6,1.0]"]


@pytest.fixture(scope="module", params=["nominal", "worlds"])
def finished(request, tmp_path_factory):
    cfg = config.load("quick", TINY + (WORLDS if request.param == "worlds" else []))
    out = tmp_path_factory.mktemp(request.param) / "run"
    run_lib.run(cfg, out, video=False, log=io.StringIO())
    return cfg, out


@pytest.mark.slow
@pytest.mark.xla_sensitive
def test_every_result_reevaluates_to_the_runs_numbers(finished):
    cfg, out = finished
    found = reproduce.origins(out, cfg)
    with open(out / "results.csv", newline="") as fh:
        rows = {r["name"]: r for r in csv.DictReader(fh)}
    assert sorted(found) == sorted(rows) == ["W1", "W2", "W3"]
    for name, origin in found.items():
        assert 0 <= origin.generation < cfg.ga.generations and origin.batch == 18
        obj, fallen = reproduce.reevaluate(cfg, origin, "mujoco")
        assert np.array_equal(obj, origin.objectives), (name, obj, origin.objectives)
        # ... and so the very text of the run's results.csv
        assert [f"{v:.6g}" for v in obj] == [rows[name][k] for k in
                                            ("vibration", "velocity", "wsm")]
        genes = ("A_FL", "A_HL", "K_FL", "K_HL", "O_FL", "O_HL", "w_sw")
        np.testing.assert_array_equal(  # the CSV's 9 digits round-trip the float32 genome
            origin.genome, np.array([rows[name][g] for g in genes], np.float32))


@pytest.mark.slow
def test_nsga2_checkpoint_with_infinite_crowding_loads(finished):
    """NSGA-II's crowding distance is inf at the ends of a front: a value, not damage (the
    resume check once refused it)."""
    cfg, out = finished
    if cfg.algorithm != "nsga2":
        pytest.skip("an NSGA-II run")
    carry, done = rundir.load_checkpoint(out, optimizer.init_carry(cfg), cfg)
    assert done == cfg.ga.generations and np.isinf(np.asarray(carry.state.crowding)).any()


def test_a_run_evaluated_as_one_program_is_refused(finished):
    cfg, out = finished
    origin = reproduce.locate(out, "W2", cfg)
    one_program = reproduce.Origin(**{**origin.__dict__, "chunk": None})
    with pytest.raises(rundir.RunDirError, match="physics.chunk: null"):
        reproduce.reevaluate(cfg, one_program, "mujoco")
    assert reproduce.layout(one_program) == (1, 0)
    assert reproduce.layout(origin) == (8, origin.index % 8)


@pytest.mark.slow
@pytest.mark.xla_sensitive
def test_trajectory_in_the_runs_layout_agrees_to_rounding(finished):
    cfg, out = finished
    origin = reproduce.locate(out, "W2", cfg)
    tr = trajectory.simulate(origin.genome, cfg.eval.seconds, cfg=cfg,
                             layout=reproduce.layout(origin))
    o = tr.objectives
    if not cfg.world_spec().active:  # a nominal run: the same physics as the run
        # (another program: its rounding used at most 8 % of this tolerance with each of
        # the 5 XLA CPU flag sets of tests/test_cpg.py's reference check, 2026-12-19)
        np.testing.assert_allclose([o.vibration, o.velocity, o.wsm], origin.objectives,
                                   rtol=1e-5, atol=1e-5)


@pytest.mark.slow
def test_replay_prints_the_runs_numbers_bit_for_bit(finished, tmp_path, capsys):
    cfg, out = finished
    if cfg.world_spec().active:
        pytest.skip("one replay is enough (the worlds are checked above)")
    assert replay.main([str(out), "--name", "W2", "--fps", "5", "--width", "96", "--height",
                        "72", "--out", str(tmp_path / "w2.gif")]) == 0
    printed = capsys.readouterr().out
    assert "run's evaluation re-run (mujoco" in printed
    assert "the run's numbers, bit for bit" in printed
    # --seconds equal to the run's is the run's duration; another one is a different gait
    common = ["--name", "W2", "--fps", "5", "--width", "96", "--height", "72", "--force"]
    assert replay.main([str(out), *common, "--seconds", f"{cfg.eval.seconds:g}", "--out",
                        str(tmp_path / "w2.gif")]) == 0
    assert "the run's numbers, bit for bit" in capsys.readouterr().out
    assert replay.main([str(out), *common, "--seconds", "0.2", "--out",
                        str(tmp_path / "w2b.gif")]) == 0
    assert "not re-run (--seconds 0.2 differs from the run's 0.3)" in capsys.readouterr().out


def test_locate_refuses_a_damaged_evaluated_file(finished, tmp_path):
    cfg, out = finished
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "evaluated.npz").unlink()
    with pytest.raises(rundir.RunDirError, match="no evaluated.npz"):
        reproduce.origins(copy, cfg)
    with pytest.raises(rundir.RunDirError, match="no result named 'T9'"):
        reproduce.locate(out, "T9", cfg)
