"""The closed loop on robots other than the ERS-7 (docs/closed-loop.md#on-any-robot): go1lite's
signs, servo and stand in the loop (a constant supervisor gives its open loop's samples bit for
bit), its own leg geometry, the switch study on go1lite and on quad12 (tests/robots/quad12,
through `robot add`'s robot.yaml), default gaits per robot, a bad --robot in one line. MuJoCo C,
2-3 s rollouts, 2-3 worlds."""

import contextlib
import io
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait import cli, steer
from mjx_gait.loop import closedloop, legs, simulator, switching
from mjx_gait.loop import supervisors as sv
from mjx_gait.loop.options import SwitchOptions
from mjx_gait.sim import model, mujocosim, physics

QUAD12 = Path(__file__).parent / "robots" / "quad12" / "quad12.xml"
GO1 = model.PhysicsOptions(robot="go1lite")


def test_a_constant_supervisor_on_go1lite_is_its_open_loop_bit_for_bit():
    """go1lite's signs (fore hip -1, knees -1), stand and servo constants in the loop: the
    samples equal the open loop's (`physics.controls`, which applies them) exactly."""
    robot = model.robot_of(GO1)
    assert not robot.identity_signs
    cs, t = simulator.make(2.0, GO1, nthread=2)
    g = switching.default_gaits(robot)
    ctrl = jax.jit(lambda g: physics.controls(g, t, servo="webots", robot=robot))(jnp.asarray(g))
    ref = mujocosim.MujocoSim(t, GO1).rollout(np.asarray(ctrl))
    out, log = cs.rollout(sv.CONSTANT, closedloop.LoopOptions(), g, sv.constant_params(g))
    np.testing.assert_array_equal(out, ref)
    # the ERS-7's signs on go1lite (the bug this fixed) would not be its open loop
    ers7 = model.robot_of(model.PhysicsOptions())
    with pytest.raises(ValueError, match="not the simulator's robot 'go1lite'"):
        cs.rollout(sv.CONSTANT, closedloop.LoopOptions(robot=ers7), g, sv.constant_params(g))


def test_leg_geometry_is_each_robots_own():
    """paw_depth is go1lite's forward kinematics (its signs and axes), not the ERS-7's."""
    import mujoco
    robot = model.robot_of(GO1)
    m = model.load(GO1)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    hip = np.array([-45, -45, 45, 45]) + rng.uniform(-20, 20, 4)
    knee = rng.uniform(60, 110, 4)
    d.qpos[:] = m.qpos0
    q = np.stack([hip, knee], -1).reshape(-1) * robot.sign_array  # CPG -> model angles
    d.qpos[model.joint_qpos_adr(m)] = np.radians(q)
    mujoco.mj_kinematics(m, d)
    fk = [d.xpos[m.body(f"{leg}_thigh").id][2] - d.geom_xpos[m.geom(paw).id][2]
          for leg, paw in zip(model.LEGS, robot.paw_geoms)]
    got = legs.paw_depth(jnp.asarray(hip, jnp.float32), jnp.asarray(knee, jnp.float32), robot)
    np.testing.assert_allclose(np.asarray(got), fk, atol=1e-6)
    straight = np.asarray(legs.paw_depth(jnp.zeros(4), jnp.zeros(4), robot))
    np.testing.assert_allclose(straight, 0.426, atol=1e-6)  # thigh + calf 0.213 m each
    assert np.all(np.asarray(legs.paw_depth(jnp.zeros(4), jnp.zeros(4))) < 0.14)  # the ERS-7's


def test_default_gaits_per_robot():
    np.testing.assert_array_equal(switching.default_gaits(),
                                  np.asarray(switching.DEFAULT_GAITS, np.float32))
    np.testing.assert_array_equal(switching.default_gaits("ers7"),
                                  np.asarray(switching.DEFAULT_GAITS, np.float32))
    go1 = switching.default_gaits("go1lite")
    assert go1.shape == (2, 7) and go1[0, 6] > go1[1, 6]  # its robot.yaml's, fastest first
    from mjx_gait.sim import genome
    genome.space(model.robot_of(GO1).genome).check_feasible(go1[0])


def test_switch_on_go1lite_walks_forward_upright_on_the_flat():
    """Both default gaits and the switcher, 3 s (the rough part not reached), 2 worlds."""
    out = io.StringIO()
    rows = switching.study(SwitchOptions(worlds=2, seconds=3.0, robot="go1lite"),
                           log=lambda s: out.write(f"{s}\n"))
    assert "robot go1lite: reference speed 225.5 mm/s (froude" in out.getvalue()
    for r in rows:
        assert r["falls"] == 0 and r["distance_mm"] > 50.0, r


@pytest.fixture(scope="module")
def quad12(tmp_path_factory):
    """quad12's robot.yaml by `mjx-gait robot add` (it has no loop_gaits: derived ones)."""
    d = tmp_path_factory.mktemp("quad12")
    shutil.copy(QUAD12, d / "quad12.xml")
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(["robot", "add", str(d / "quad12.xml")]) == 0
    return d / "robot.yaml"


def test_switch_runs_on_quad12(quad12):
    rows = switching.study(SwitchOptions(worlds=2, seconds=2.0, robot=str(quad12)),
                           log=lambda s: None)
    assert [r["controller"] for r in rows] == ["gait 0 alone", "gait 1 alone", "switcher"]
    assert all(np.isfinite(r["distance_mm"]) for r in rows)
    g = switching.default_gaits(str(quad12))
    assert g.shape == (2, 7) and g[0, 6] > g[1, 6]


def test_a_bad_robot_is_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        steer.main(["switch", "--robot", "nosuchdog"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "argument --robot" in err[-1] and "nosuchdog" in err[-1]


def test_evolve_on_go1lite_records_its_robot_and_its_clip_replays_on_it(tmp_path):
    """A tiny `steer evolve --robot go1lite`: its default gaits are the pool, supervisor.json
    names the robot, the held-out rows are go1lite's, and evolve-clip's run of the supervisor
    is on go1lite's model (12.7 kg; the ERS-7 is not a fifth of it)."""
    import json
    from mjx_gait.loop import evolveclip
    out = tmp_path / "evo"
    assert steer.main(["evolve", "--robot", "go1lite", "--population", "4", "--generations",
                       "1", "--train-worlds", "1", "--validation-worlds", "1", "--test-worlds",
                       "2", "--seconds", "1", "--out", str(out)]) == 0
    rec = json.loads((out / "supervisor.json").read_text())
    assert rec["robot"] == "go1lite"
    np.testing.assert_array_equal(np.asarray(rec["pool"], np.float32),
                                  switching.default_gaits("go1lite"))
    held = json.loads((out / "heldout.json").read_text())
    assert all(r["worlds"] == 2 for rows in held.values() for r in rows)
    run, _ = evolveclip.simulate_one(evolveclip.load_supervisor(out / "supervisor.json"),
                                     world=0, count=2, seconds=1.0)
    mass = run.traj.m.body_subtreemass[0]
    assert run.traj.robot.name == "go1lite"
    assert mass == model.load(GO1).body_subtreemass[0]
    assert mass > 5 * model.load(model.PhysicsOptions()).body_subtreemass[0]  # not the ERS-7


def test_switch_clip_on_go1lite_runs_its_default_gaits():
    """`steer switch-clip --robot go1lite`: the run's gaits are go1lite's own defaults (named by
    their genes), not the ERS-7's amble and crawl, on go1lite's model."""
    from mjx_gait.loop import switchclip
    from mjx_gait.loop.options import SwitchClipOptions
    run = switchclip.simulate(SwitchClipOptions(out="clip.gif", robot="go1lite", worlds=1,
                                                seconds=1.0))
    np.testing.assert_array_equal(run.gaits, switching.default_gaits("go1lite"))
    assert run.names[0] == "30,30,85,85,-45,45,9"
    assert run.traj.robot.name == "go1lite"
