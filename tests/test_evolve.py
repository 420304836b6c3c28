"""The evolved switching supervisor: the chest probe (sim/model.py), the policy's signals and
switching (loop/policy.py), the changing-floor worlds, the study end to end (loop/evolve.py) and
its command line. MuJoCo C, 1-2 s rollouts; every comparison is between runs of this session."""

import dataclasses
import json
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from mjx_gait import evaluate as ev
from mjx_gait import steer
from mjx_gait.loop import evolve, stats, switching
from mjx_gait.opt import optimizer
from mjx_gait.sim import model, mujocosim, physics
from mjx_gait.loop import closedloop, policy
from mjx_gait.loop.options import EVOLVE_ALGORITHMS, EvolveOptions

STEER = np.array([30, 30, 40, 10, -5, 10, 8], np.float32)
AMBLE = np.array([45, 40, 50, 5, -5, 15, 11], np.float32)
ERS7 = model.robot_of(model.PhysicsOptions())


def test_the_probe_adds_a_sensor_and_leaves_the_physics_alone():
    t = ev.make_timing(1.0)
    plain = mujocosim.MujocoSim(t, model.PhysicsOptions(), nthread=1)
    probed = mujocosim.MujocoSim(t, model.PhysicsOptions(probe=True), nthread=1)
    assert probed.m.nsensordata == plain.m.nsensordata + 1 and "probe" not in plain.slices
    ctrl = np.asarray(jax.jit(lambda g: physics.controls(g, t, servo="webots", robot=ERS7))(
        jnp.asarray(AMBLE[None])))
    a, b = plain.rollout(ctrl), probed.rollout(ctrl)
    keep = [i for i in range(probed.m.nsensordata) if i != probed.slices["probe"][0]]
    np.testing.assert_array_equal(a, b[..., keep])  # the same run, bit for bit
    reading = b[0, :, probed.slices["probe"][0]]
    # The site sits PROBE_DROP_M below the trunk's front, looking 45 deg down: on the flat
    # floor it reads its height times sqrt(2), within the posture's sway.
    d = model.initial_data(probed.m, ERS7)
    mujoco.mj_forward(probed.m, d)
    sid = mujoco.mj_name2id(probed.m, mujoco.mjtObj.mjOBJ_SITE, model.PROBE_NAME)
    expect = d.site_xpos[sid][2] * np.sqrt(2)
    assert np.all(np.abs(reading - expect) < 0.35 * expect)
    assert np.all(reading > 0)


def test_the_probe_sees_a_hole_ahead():
    options = model.PhysicsOptions(rough_floor_mm=evolve.FLOOR_MM, probe=True)
    m = model.load(options)
    from mjx_gait.sim import worlds as worlds_lib
    n = model.TERRAIN_NROW * model.TERRAIN_NCOL
    flat = worlds_lib.Worlds(None, None, None, np.ones((1, n), np.float32))
    hole = worlds_lib.Worlds(None, None, None, np.zeros((1, n), np.float32))
    read = []
    for w in (flat, hole):
        mm = worlds_lib.mj_models(m, w)[0]
        d = model.initial_data(mm, ERS7)
        mujoco.mj_forward(mm, d)
        read.append(d.sensordata[model.sensor_slices(mm, ERS7)["probe"][0]])
        sid = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_SITE, model.PROBE_NAME)
        down = -d.site_xmat[sid].reshape(3, 3)[2, 2]  # the ray's downward direction cosine
    # The whole floor 60 mm lower: the ray (about 45 degrees down) travels 60 mm / cos further.
    assert 0.6 < down < 0.8
    assert read[1] - read[0] == pytest.approx(evolve.FLOOR_MM * 1e-3 / down, rel=1e-3)


def test_flat_shoulders_beside_the_rough_floor_replace_its_ledge():
    """floor_sides_m: beside the 1 m wide height field the floor lies at z = 0 (flat, the
    field's friction, set per world as the field's) instead of the plane z = -h: a ray down
    at y = 0.8 m meets z = 0 with the shoulders and z = -h without; over the field itself
    nothing changes."""
    from mjx_gait.sim import worlds as worlds_lib
    h = evolve.FLOOR_MM * 1e-3
    down = np.array([0.0, 0.0, -1.0])
    hit = {}
    for sides in (0.0, 1.0):
        m = model.load(model.PhysicsOptions(rough_floor_mm=evolve.FLOOR_MM, floor_sides_m=sides))
        n = model.TERRAIN_NROW * model.TERRAIN_NCOL  # a world's field, flat at its top (z = 0)
        mm = worlds_lib.mj_models(m, worlds_lib.Worlds(np.array([0.3], np.float32), None, None,
                                                       np.ones((1, n), np.float32)))[0]
        d = mujoco.MjData(mm)
        mujoco.mj_forward(mm, d)
        geomid = np.zeros(1, np.int32)
        hit[sides] = [1.0 - mujoco.mj_ray(mm, d, np.array([x, y, 1.0]), down, None, 1, -1,
                                          geomid)
                      for x, y in ((1.0, 0.8), (1.0, -1.4), (1.0, 0.0), (1.0, 1.6))]
        names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(m.ngeom)}
        assert set(model.TERRAIN_SIDE_NAMES) <= names if sides else not set(
            model.TERRAIN_SIDE_NAMES) & names
        if sides:  # the worlds' friction reaches the shoulders, as it does the field
            t = worlds_lib.Targets.of(m)
            side = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, model.TERRAIN_SIDE_NAMES[1])
            assert side in t.collide and mm.geom_friction[side, 0] == pytest.approx(0.3)
    np.testing.assert_allclose(hit[0.0], [-h, -h, 0.0, -h], atol=1e-6)
    np.testing.assert_allclose(hit[1.0], [0.0, 0.0, 0.0, -h], atol=1e-6)  # 1.6 m: beyond them
    with pytest.raises(ValueError, match="floor_sides_m"):
        model.PhysicsOptions(floor_sides_m=1.0)  # no rough floor to flank
    with pytest.raises(ValueError, match="floor_sides_m"):
        model.PhysicsOptions(rough_floor_mm=60.0, floor_sides_m=-1.0)
    sm = evolve.Study(1.0, floor_sides_m=1.0).sim.m  # the study's simulator has them too
    assert mujoco.mj_name2id(sm, mujoco.mjtObj.mjOBJ_GEOM, model.TERRAIN_SIDE_NAMES[0]) >= 0


def _sensed(roll=0.0, pitch=0.0, acc=(0, 0, policy.G), contact=(1, 1, 1, 1), paws=None,
            probe=-1.0, t=0.0):
    paws = np.zeros((4, 3)) if paws is None else paws
    return closedloop.Sensed(jnp.float32(roll), jnp.float32(pitch), jnp.float32(0),
                             jnp.asarray(acc, jnp.float32), jnp.asarray(contact, bool),
                             jnp.zeros(2), jnp.zeros(3), jnp.float32(t),
                             jnp.asarray(paws, jnp.float32), jnp.float32(probe))


def _params(**genes):
    g = dict(zip(policy.NAMES, (policy.LOWER + policy.UPPER) / 2))
    g.update(genes)
    one = policy.params(np.array([[g[n] for n in policy.NAMES]], np.float32),
                        np.stack([AMBLE, STEER]))
    return jax.tree.map(lambda a: a[0], one)


def test_signals_are_the_documented_scaled_measures():
    p = _params()
    s0 = policy._init(p)
    f, att, paws, probe0 = policy.signals(p, s0, _sensed(roll=5, pitch=-20, probe=0.16))
    # first sample: no rates, no slip; tilt = max(|roll|, |pitch|) / 10; a calm accelerometer
    np.testing.assert_allclose(np.asarray(f), [2.0, 0, 0, 0, 0, 0, 0], atol=1e-6)
    s1 = s0._replace(k=jnp.int32(1), last=att, paws=paws, probe0=probe0,
                     probe_last=jnp.float32(0.175))
    dt = float(p["sample_s"])
    moved = np.zeros((4, 3))
    moved[0, 0] = 0.0015  # LF slides 1.5 mm in one sample, in contact; RH moves in swing
    moved[3, 0] = 0.01
    f, *_ = policy.signals(p, s1, _sensed(roll=8, pitch=-20, acc=(0, 0, policy.G + 2.5),
                                          contact=(1, 1, 1, 0), paws=moved, probe=0.18))
    slip = 1.5 / dt / 3  # mm/s, the mean over the three paws down
    np.testing.assert_allclose(np.asarray(f), [2.0, 3 / dt / 100, 0.5, slip / 50, 0,
                                               0.02 / 0.01, 0.005 / dt / 0.1], rtol=1e-4)
    f, *_ = policy.signals(p, s1, _sensed(contact=(0, 1, 0, 0), paws=np.zeros((4, 3))))
    assert float(f[4]) == 1.0  # support lost: at most one paw down


def test_the_policy_switches_on_its_alarm_with_hysteresis_and_dwell():
    w = np.zeros(6)
    w[0] = 1.0  # tilt only
    p = _params(**dict(zip(policy.NAMES[:6], w)), up=1.0, hysteresis=0.5, filter_s=0.05,
                dwell_s=0.3, transition_s=0.2, fast=0.0, calm=0.99)
    st = policy._init(p)
    seen = []
    for k, tilt in enumerate([0] * 5 + [20] * 20 + [7] * 20 + [2] * 30):
        st, cmd = policy._step(p, st, _sensed(roll=tilt, t=k * 0.03))
        seen.append(int(st.calm))
        np.testing.assert_array_equal(np.asarray(cmd.genome), [AMBLE, STEER][int(st.calm)])
        assert float(cmd.tau_s) == pytest.approx(0.2)
    one = policy.params(np.array([[dict(zip(policy.NAMES, policy.LOWER))[n] if n != "calm"
                                   else 0.99 for n in policy.NAMES]], np.float32),
                        np.stack([AMBLE, STEER]), pool_family=[0, 1])
    one = jax.tree.map(lambda a: a[0], one)
    _, cmd = policy._step(one, policy._init(one), _sensed())
    assert int(cmd.family) == 0  # the fast gait's family (the pool's first)
    assert policy._step(p, st, _sensed())[1].family is None  # one family: no family command
    seen = np.array(seen)
    assert seen[:5].sum() == 0 and seen[5:25].max() == 1  # up on the tilt
    first = int(np.argmax(seen))
    assert first * 0.03 >= 0.3 - 1e-6  # not before the dwell since the start
    assert seen[25:45].min() == 1  # 7 deg (0.7) is inside the hysteresis band [0.5, 1]
    assert seen[-1] == 0  # 2 deg (0.2) is below it: back to the fast gait


def test_the_any_rule_is_a_threshold_per_filtered_signal():
    """combine "any": the alarm is max_i w_i f_i of each signal filtered on its own, so one
    signal over its own threshold up / w_i trips it, and two signals each below theirs do not,
    though their weighted sum is over `up` (what the summed rule would switch on)."""
    w = dict.fromkeys(policy.NAMES[:6], 0.0)
    w.update(w_tilt=1.0, w_vibration=0.5)
    p = _params(**w, up=1.0, hysteresis=0.5, filter_s=0.05, dwell_s=0.1, fast=0.0, calm=0.99)
    dt = float(p["sample_s"])

    def run(step, tilt_deg, acc_g):
        st = policy._init(p)
        for k in range(40):
            st, _ = step(p, st, _sensed(roll=tilt_deg, acc=(0, 0, policy.G + acc_g), t=k * dt))
        return st

    # tilt 0.8 (8 deg / 10) and vibration 0.5 x 1.2 (6 m/s^2 / 5) = 0.6: each below up = 1
    both = run(policy._step_any, 8.0, 6.0)
    np.testing.assert_allclose(np.asarray(both.level)[[0, 2]], [0.8, 1.2], rtol=1e-3)
    assert float(both.alarm) == pytest.approx(0.8, rel=1e-3) and int(both.calm) == 0
    assert int(run(policy._step, 8.0, 6.0).calm) == 1  # the sum, 1.4, is over up
    assert int(run(policy._step_any, 12.0, 0.0).calm) == 1  # tilt alone over its threshold
    assert int(run(policy._step_any, 0.0, 11.0).calm) == 1  # vibration 0.5 x 2.2 = 1.1
    assert policy.COMBINE["any"].step is policy._step_any


def _run_probe(genes, readings, step=policy._step_any):
    p = jax.tree.map(lambda a: a[0], policy.params(np.asarray([genes], np.float32),
                                                   np.stack([AMBLE, STEER])))
    st, calm, alarms = policy._init(p), [], []
    for k, r in enumerate(readings):
        st, cmd = step(p, st, _sensed(probe=r, t=k * 0.03))
        calm.append(int(st.calm))
        alarms.append(float(st.alarm))
    return np.array(calm), np.array(alarms)


def test_the_probe_rate_sees_a_broken_floor_ahead_and_not_a_slope():
    """The 14-gene genome (`GENES_RATE`) weighs the probe's rate |reading - last| / 30 ms: a
    reading that jumps from sample to sample (a rough floor ahead) trips it, one that drifts
    as far but slowly (a slope ahead) does not; a missing reading (-1) is no rate. The
    13-gene genome is the six-signal policy: blind to it, whatever the reading does."""
    g = dict(zip(policy.NAMES, policy.LOWER))
    g.update(up=1.0, hysteresis=0.5, filter_s=0.05, dwell_s=0.1, fast=0.0, calm=0.99)
    base = [g[n] for n in policy.NAMES]
    rate = base + [1.0]  # w_probe_rate: the threshold is 0.1 m/s, 3 mm a sample
    rng = np.random.default_rng(0)
    rough = 0.16 + np.concatenate([np.zeros(10), rng.uniform(0, 0.03, 40)])  # jumps, mean 15 mm
    slope = 0.16 + np.concatenate([np.zeros(10), np.linspace(0, 0.04, 40)])  # 1 mm a sample
    assert _run_probe(rate, rough)[0][-1] == 1 and _run_probe(rate, slope)[0].max() == 0
    gaps = np.where(np.arange(50) % 2 == 0, -1.0, rough)  # every other sample missing
    assert _run_probe(rate, gaps)[1].max() == 0
    for step in (policy._step, policy._step_any):
        calm, alarm = _run_probe(base, rough, step)
        assert calm.max() == 0 and alarm.max() == 0  # every weight 0 but the rate's: no alarm
    # w_probe_rate = 0 is the 13-gene policy: the same alarms, bit for bit (rule "any")
    w = dict(g, w_tilt=0.5, w_probe=0.3)
    base, off = [w[n] for n in policy.NAMES], [w[n] for n in policy.NAMES] + [0.0]
    np.testing.assert_array_equal(_run_probe(base, rough)[1], _run_probe(off, rough)[1])
    assert policy.decode(off)["w_probe_rate"] == 0.0 and len(policy.decode(base)) == 13
    with pytest.raises(ValueError, match="w_probe_rate outside"):
        policy.params(np.asarray([base + [2.0]], np.float32), np.stack([AMBLE, STEER]))
    with pytest.raises(ValueError, match=r"\(N, 13\) or \(N, 14\)"):
        policy.params(np.zeros((1, 12), np.float32), np.stack([AMBLE, STEER]))


def test_a_loop_across_families_can_start_on_the_fast_gaits_family():
    """policy.params(start_on_fast=True): each robot settles and its CPG starts on its fast
    gait's family (closedloop.start's start_family), exactly as a loop whose first family is
    that one; without it every robot starts on the loop's first family."""
    from mjx_gait.loop import chunked
    t = ev.make_timing(1.0)
    genes = np.array([[dict(zip(policy.NAMES, policy.LOWER))[n] if n not in ("up", "fast", "calm")
                       else {"up": 3.0, "fast": f, "calm": 1 - f}[n] for n in policy.NAMES]
                      for f in (0.0, 0.99)], np.float32)  # never switches; fast: crawl, trot
    pool, fam = np.stack([STEER, STEER]), np.array([0, 1], np.int32)
    cs = chunked.ChunkedSim(t, nthread=2)
    opts = closedloop.LoopOptions(families=("crawl", "trot"))
    p = policy.params(genes, pool, pool_family=fam, start_on_fast=True)
    np.testing.assert_array_equal(np.asarray(p["start_family"]), [0, 1])
    pre, st = closedloop.start(policy.POLICY, opts, t, pool, p)
    trot_first = closedloop.LoopOptions(gait="trot", families=("trot", "crawl"))
    p_t = policy.params(genes[[0, 0]], pool, pool_family=[0, 1])  # both trot, no start_family
    pre_t, st_t = closedloop.start(policy.POLICY, trot_first, t, pool, p_t)
    np.testing.assert_array_equal(np.asarray(pre[1]), np.asarray(pre_t[1]))
    np.testing.assert_array_equal(np.asarray(st.u[1]), np.asarray(st_t.u[1]))
    np.testing.assert_array_equal(np.asarray(st.family), [0, 1])
    assert not np.array_equal(np.asarray(pre[0]), np.asarray(pre_t[0]))  # crawl's settle
    out, log = cs.rollout(policy.POLICY, opts, pool, p)
    # the trot starter against the trot alone on a loop that starts trotting
    ref, _ = cs.rollout(policy.POLICY, trot_first, pool, p_t)
    np.testing.assert_array_equal(out[1], ref[1])
    assert np.all(log["family"][1] == 1) and np.all(log["family"][0] == 0)
    crawl_first = policy.params(genes, pool, pool_family=fam)
    assert "start_family" not in crawl_first
    with pytest.raises(ValueError, match="start_on_fast"):
        policy.params(genes, pool, start_on_fast=True)
    with pytest.raises(ValueError, match="start_family"):
        closedloop.start(policy.POLICY, closedloop.LoopOptions(), t, pool, p)


def test_the_study_passes_its_combine_rule_and_start_to_every_rollout(monkeypatch):
    """evolve.Study(combine, start_on): `policies` runs `policy.COMBINE[combine]` with each
    genome's fast gait's family as its start (start_on "fast", several families), the first
    family otherwise; a bad rule or start is a one-line error before any simulator is built."""
    seen = []
    pool, fam = np.stack([STEER, AMBLE]), np.array([0, 1], np.int32)
    genes = np.array([[dict(zip(policy.NAMES, policy.LOWER))[n] if n not in ("fast", "calm")
                       else {"fast": f, "calm": 0.0}[n] for n in policy.NAMES]
                      for f in (0.0, 0.99)], np.float32)  # fast: the crawl, the trot
    for combine, start_on in (("any", "fast"), ("sum", "first")):
        st = evolve.Study(1.0, families=("crawl", "trot"), combine=combine, start_on=start_on)
        monkeypatch.setattr(st, "run", lambda sup, starts, p, models, opts=None: seen.append(
            (sup, np.asarray(starts), p)) or (None, None))
        st.policies(genes, pool, [None], fam)
        sup, starts, p = seen[-1]
        assert sup is policy.COMBINE[combine]
        np.testing.assert_array_equal(starts, pool)  # each starts on its fast gait
        if start_on == "fast":
            np.testing.assert_array_equal(np.asarray(p["start_family"]), [0, 1])
        else:
            assert "start_family" not in p
    for bad in ({"combine": "max"}, {"start_on": "calm"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            evolve.Study(1.0, **bad)


def test_a_command_transition_time_sets_the_pace_of_the_genes():
    t = ev.make_timing(0.5)
    from mjx_gait.loop import supervisors as sv
    g = STEER[None]
    st = closedloop.start(sv.CONSTANT, closedloop.LoopOptions(), t, g, sv.constant_params(g))[1]
    st = jax.tree.map(lambda a: a[0], st)
    row = jnp.zeros(mujocosim.MujocoSim(t, nthread=1).m.nsensordata)
    slices = mujocosim.MujocoSim(t, nthread=1).slices
    moved = []
    for tau in (0.05, 1.0):
        sup = closedloop.Supervisor(lambda p: jnp.zeros(()), lambda p, s, x: (
            s, closedloop.Command(jnp.asarray(AMBLE), jnp.float32(0), tau_s=jnp.float32(tau))))
        new, _, _ = closedloop.plan_block(sup, closedloop.LoopOptions(), t, None, st, row, slices)
        moved.append(float(jnp.abs(new.genome - st.genome).max()))
    assert moved[0] > 5 * moved[1] > 0


def test_changing_floors_have_their_kinds_edges_and_ranges():
    w, info = evolve.changing_floors(7, 12)
    again, _ = evolve.changing_floors(7, 12)
    np.testing.assert_array_equal(w.terrain, again.terrain)
    assert sorted(set(info["kind"])) == sorted(evolve.KINDS)
    assert all((info["kind"] == k).sum() == 3 for k in evolve.KINDS)
    x = model.TERRAIN_X[0] + model.TERRAIN_CELL_M * np.arange(model.TERRAIN_NCOL)
    t = np.asarray(w.terrain).reshape(12, model.TERRAIN_NROW, model.TERRAIN_NCOL)
    z = (t - 1.0) * evolve.FLOOR_MM  # mm
    for i, kind in enumerate(info["kind"]):
        before, after = x < info["edge_m"][i], x >= info["edge_m"][i] + 0.02
        assert np.all(z[i][:, before] == 0)
        if kind == "flat":
            assert np.all(z[i] == 0)
        elif kind in ("rough", "slippery"):
            assert -z[i][:, after].min() <= info["param"][i] + 1e-3
            assert z[i][:, after].std() > 1.0
        else:
            assert evolve.DEPTH_MM[0] - 1 <= -z[i].min() <= evolve.DEPTH_MM[1] + 1
            assert np.all(z[i][:, -1] == 0)  # back up before the patch ends
    slippery = info["kind"] == "slippery"
    assert np.all(w.friction[slippery] <= evolve.SLIPPERY[1])
    assert np.all(w.friction[~slippery] >= evolve.FRICTION[0])


def test_run_gaits_pool_a_runs_moving_gaits_fastest_first(tmp_path):
    from mjx_gait.sim.genome import GENES
    (tmp_path / "results.csv").write_text(  # a run's results.csv (`results.write_results_csv`)
        f"name,w_a,w_v,w_wsm,vibration,velocity,wsm,fx,{','.join(GENES)}\n"
        "T1,1,0,0,0.01,2.0,30,0.01,1,1,50,10,-20,0,2\n"
        "T2,0,1,0,0.5,80,-10,40,40,35,45,8,-5,12,9\n"
        "T3,0,0,1,0.6,120,-20,5,45,40,50,5,-5,15,11\n")
    g = evolve.run_gaits(tmp_path)
    np.testing.assert_array_equal(g[:, -1], [11, 9])
    opts = EvolveOptions(gaits_from=str(tmp_path))
    pool, fam = evolve.pool_of(opts)  # the amble is in both: kept once
    assert len(pool) == 3 and np.array_equal(pool[0], switching.DEFAULT_GAITS[0])
    np.testing.assert_array_equal(fam, [0, 0, 0])
    pool2, fam2 = evolve.pool_of(dataclasses.replace(opts, families=("crawl", "trot")))
    # each genome in each family, family-major
    np.testing.assert_array_equal(pool2, np.concatenate([pool, pool]))
    np.testing.assert_array_equal(fam2, [0, 0, 0, 1, 1, 1])
    with pytest.raises(FileNotFoundError, match="--gaits-from"):
        evolve.run_gaits(tmp_path / "nope")


def test_cli_errors_are_one_line_before_any_work(tmp_path, capsys):
    assert set(EVOLVE_ALGORITHMS) <= set(optimizer.REGISTRY)
    with pytest.raises(SystemExit) as e:
        steer.main(["evolve", "--population", "1"])
    assert e.value.code == 2 and "--population" in capsys.readouterr().err
    assert steer.main(["evolve", "--gaits-from", str(tmp_path / "missing"),
                       "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--gaits-from" in err
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "supervisor.json").write_text("{}")
    assert steer.main(["evolve", "--out", str(tmp_path / "o")]) == 2
    assert "--force" in capsys.readouterr().err
    assert (tmp_path / "o" / "supervisor.json").read_text() == "{}"
    assert steer.main(["evolve", "--probe-rate", "--no-probe", "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--probe-rate" in err and not (tmp_path / "p").exists()


@pytest.mark.slow
def test_a_small_evolution_runs_end_to_end_and_scores_every_controller(tmp_path, capsys):
    out = tmp_path / "evo"
    code = steer.main(["evolve", "--population", "4", "--generations", "2",
                       "--train-worlds", "2", "--validation-worlds", "2", "--test-worlds", "4",
                       "--seconds", "1", "--combine", "any", "--choose", "safest",
                       "--probe-rate", "--out", str(out)])
    assert code == 0
    assert "the safest pool gait on validation" in capsys.readouterr().out
    rec = json.loads((out / "supervisor.json").read_text())
    assert rec["combine"] == "any" and rec["choose"] == "safest" and rec["start_on"] == "first"
    assert len(rec["genes"]) == len(policy.GENES_RATE) and len(rec["history"]) == 2
    assert rec["probe_rate"] and "w_probe_rate" in rec["decoded"]
    names, lower, upper = policy.genome(probe_rate=True)
    assert np.all(np.asarray(rec["genes"]) >= lower - 1e-5)
    assert (out / "front.csv").read_text().splitlines()[0].endswith(",calm,w_probe_rate")
    held = json.loads((out / "heldout.json").read_text())
    assert len(held) == 2
    for rows in held.values():
        names = [r["controller"] for r in rows]
        assert names[:3] == ["gait 0 alone", "gait 1 alone", "tilt switcher (12/3 deg)"]
        assert names[3] == "evolved supervisor" and names[-1] == evolve.ORACLE
        assert all(r["worlds"] == 4 for r in rows)
        bound = rows[-1]  # per world a single gait that did not fall, if one did not
        assert bound["falls"] <= min(r["falls"] for r in rows[:2])
        assert sum(bound["gaits_used"].values()) == 4
        evolved = rows[3]  # the paired test against the same worlds' single gaits
        paired = evolved["single_gaits_paired"]
        assert set(paired) >= {"distance_gain_mm", "distance_gain_ci", "dominates"}
        fastest = next(r for r in rows if r["controller"] == evolved["single_gaits"]["fastest"])
        assert paired["distance_gain_mm"] == pytest.approx(
            evolved["distance_mm"] - fastest["distance_mm"], abs=1e-6)
        assert evolved["switches_per_run"] >= 0
    first = next(iter(held.values()))
    assert set(first[0]["by_kind"]) == set(evolve.KINDS)
    assert (out / "front.png").stat().st_size > 1000
    lines = (out / "front.csv").read_text().splitlines()
    assert lines[0].split(",")[:4] == ["front", *evolve.OBJECTIVES] and len(lines) == 5
    # Its clip: the chunked run replayed from its controls, bit for bit, and a side view.
    capsys.readouterr()
    assert steer.main(["--json", str(tmp_path / "clip.json"), "evolve-clip", "--supervisor",
                       str(out / "supervisor.json"), "--world", "1", "--test-worlds", "4",
                       "--seconds", "1", "--out", str(tmp_path / "evo.gif"), "--png",
                       str(tmp_path / "side.png"), "--width", "64", "--height", "48"]) == 0
    res = json.loads((tmp_path / "clip.json").read_text())
    assert res["replay_equals_run"] and res["kind"] == "rough"
    assert (tmp_path / "evo.gif").stat().st_size > 1000
    assert (tmp_path / "side.png").stat().st_size > 1000
    assert steer.main(["evolve-clip", "--supervisor", str(out / "front.csv"),
                       "--out", str(tmp_path / "x.gif")]) == 2
    assert "supervisor.json" in capsys.readouterr().err


def test_a_run_stopped_after_its_validation_goes_on_without_searching_again(tmp_path,
                                                                            monkeypatch):
    """evolve writes CHECKPOINT once the search and validation are done; started again with
    the same options (a run stopped in its held-out comparison) it goes straight on to the
    comparison, choosing the same supervisor; other options are a one-line error naming the
    file and the option, and force starts over."""
    from mjx_gait.opt import search
    out = tmp_path / "evo"
    # the shapes of the end-to-end test above (its compiled programs serve this one too)
    opts = EvolveOptions(population=4, generations=1, train_worlds=2, validation_worlds=2,
                         test_worlds=4, seconds=1.0, combine="any", probe_rate=True,
                         out=str(out))
    seen = []

    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(evolve, "heldout", stop)
    with pytest.raises(KeyboardInterrupt):
        evolve.evolve(opts, log=lambda *_: None)
    done = json.loads((out / evolve.CHECKPOINT).read_text())
    assert not (out / "supervisor.json").exists() and (out / "front.csv").exists()
    assert len(done["final"][0]) == len(policy.GENES_RATE) and done["history"]

    def no_search(*a, **k):
        raise AssertionError("searched again")

    monkeypatch.setattr(search, "minimize", no_search)
    monkeypatch.setattr(evolve, "heldout", lambda st, chosen, *a, **k: seen.append(chosen) or {})
    monkeypatch.setattr(evolve, "plot_front", lambda *a, **k: None)
    evolve.evolve(opts, log=seen.append)
    rec = json.loads((out / "supervisor.json").read_text())
    assert rec["genes"] == pytest.approx(done["final"][done["chosen"]])
    assert rec["history"] == done["history"] and rec["train_s"] == done["train_s"]
    assert any(evolve.CHECKPOINT in str(m) and "going on" in str(m) for m in seen)
    other = dataclasses.replace(opts, seed=1)
    with pytest.raises(ValueError, match=r"validation.json: from other options \(seed\)"):
        evolve.evolve(other, log=lambda *_: None)
    with pytest.raises(AssertionError, match="searched again"):  # force: starts over
        evolve.evolve(dataclasses.replace(other, force=True), log=lambda *_: None)


def test_a_config_file_gives_a_demos_options_and_the_command_line_wins(tmp_path, capsys):
    parser = steer.parser()
    cfg = tmp_path / "evolve.yaml"
    cfg.write_text("population: 6\ngaits: [[45, 40, 50, 5, -5, 15, 11], [30, 30, 40, 10, -5, "
                   "10, 8]]\nno_probe: true\nseconds: 2\ntest_worlds: 8\n")
    args = parser.parse_args(["evolve", "--config", str(cfg), "--seconds", "3", "--set",
                              "test_worlds=9", "--set", "families=[crawl, trot]"])
    opts = steer.options(args, EvolveOptions)
    assert isinstance(opts, EvolveOptions) and opts.population == 6 and opts.no_probe
    assert opts.seconds == 3.0 and opts.test_worlds == 9 and opts.families == ("crawl", "trot")
    np.testing.assert_array_equal(np.asarray(opts.gaits, np.float32), np.stack([AMBLE, STEER]))
    assert opts.train_worlds == EvolveOptions().train_worlds == 12  # the record's default
    for bad, words in (("test_worlds=0", "--set: test_worlds: must be 1..4096"),
                       ("seed", "--set seed: expected key=value"),
                       ("worlds=3", "--set: unknown key 'worlds'")):
        with pytest.raises(ValueError, match=words):
            steer.options(parser.parse_args(["evolve", "--set", bad]), EvolveOptions)
    cfg.write_text("populations: 6\n")
    assert steer.main(["evolve", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'populations'" in err and str(cfg) in err
    cfg.write_text("- 1\n")
    assert steer.main(["evolve", "--config", str(cfg)]) == 2
    assert "mapping" in capsys.readouterr().err
    cfg.write_text("population: 1\n")  # the value goes through the option's own check
    assert steer.main(["evolve", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{cfg}: population: must be 2..4096, got 1" in err
    cfg.write_text("gaits: [[45, 40, 50, 5, -5, 15, 500]]\n")  # a genome: its box, one line
    assert steer.main(["evolve", "--config", str(cfg)]) == 2
    assert "gaits: w_sw = 500 is outside its box" in capsys.readouterr().err


@pytest.mark.slow
def test_common_worlds_and_an_elite_archive_re_scored_on_fresh_ones(tmp_path, monkeypatch):
    seeds = []
    draw = evolve.changing_floors

    def spy(seed, count, *a):
        seeds.append((seed, count))
        return draw(seed, count, *a)

    monkeypatch.setattr(evolve, "changing_floors", spy)
    # The held-out comparison is another test's (above); here only the search and the choice.
    monkeypatch.setattr(evolve, "heldout", lambda *a, **k: {"none": []})
    monkeypatch.setattr(evolve, "plot_front", lambda *a, **k: None)
    out = tmp_path / "evo"
    opts = EvolveOptions(population=4, generations=2, train_worlds=2, validation_worlds=3,
                         test_worlds=4, seconds=1.0, crn=True, reeval_elite=2, out=str(out))
    lines = []
    evolve.evolve(opts, log=lines.append)
    # Per generation: the training worlds (the same under crn), then the archive's fresh ones;
    # then the validation worlds.
    assert seeds == [(100_003, 2), (300_009, 2), (100_003, 2), (300_010, 2), (500, 3)]
    assert sum("archive of 2, re-scored on 2 fresh worlds" in t for t in lines) == 2
    rec = json.loads((out / "supervisor.json").read_text())
    assert rec["crn"] is True and rec["reeval_elite"] == 2
    assert len(rec["archive"]) == 2 and rec["chosen_from"] in ("population", "archive")
    # every member was re-scored at least once after it came in
    assert all(a["world_sets"] >= 2 for a in rec["archive"])
    falls = [a["fallen_share"] for a in rec["archive"]]
    assert falls == sorted(falls)  # best first: the fewest falls
    # The final choice among the final population and the archive's members not in it.
    rows = (out / "front.csv").read_text().splitlines()
    assert 1 + 4 <= len(rows) <= 1 + 4 + len(rec["archive"])


class _Measures(NamedTuple):
    velocity: np.ndarray
    fallen: np.ndarray
    vibration: np.ndarray
    wsm: np.ndarray


def test_held_out_rows_carry_intervals_and_the_verdict_against_the_single_gaits():
    rng = np.random.default_rng(0)
    kinds = np.array([evolve.KINDS[i % 4] for i in range(64)])

    def row(name, speed_mm_s, falls):
        fallen = np.arange(64) < falls
        m = _Measures(rng.normal(speed_mm_s, 5.0, 64), fallen, np.full(64, 0.5),
                      np.zeros(64))
        return evolve._row(name, m, 12.0, kinds)

    fast, safe, evolved = row("gait 0 alone", 100.0, 5), row("gait 1 alone", 60.0, 0), \
        row("evolved supervisor", 110.0, 0)
    assert fast["falls"] == 5 and fast["fall_rate"] == 5 / 64  # the existing keys stay
    lo, hi = fast["distance_mm_ci"]
    assert lo < fast["distance_mm"] < hi and hi - lo < 4 * 5.0 * 12 / 8  # about 2 x 1.96 SE
    assert fast["fall_rate_ci"][0] < 5 / 64 < fast["fall_rate_ci"][1]
    v = stats.versus_single_gaits(evolved, [fast, safe])
    assert v["fastest"] == "gait 0 alone" and v["safest"] == "gait 1 alone"
    assert v["distance_above"] and v["falls_at_most"] and v["dominates"]
    assert not stats.versus_single_gaits(row("evolved", 100.0, 0), [fast, safe])["dominates"]


def test_the_selection_options_parse_and_a_bad_one_is_one_line(capsys):
    opts = steer.options(steer.parser().parse_args(["evolve", "--crn", "--reeval-elite", "3"]),
                         EvolveOptions)
    assert opts.crn and opts.reeval_elite == 3
    assert not EvolveOptions().crn and EvolveOptions().reeval_elite == 0  # off by default
    with pytest.raises(SystemExit) as e:
        steer.main(["evolve", "--reeval-elite", "-1"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "--reeval-elite: must be 0..4096, got -1" in err


def test_the_pools_own_front_keeps_the_best_of_every_kind_of_floor():
    kinds = np.array(["flat", "rough"] * 4)
    flat = kinds == "flat"
    # gait 0: fast on the flat, falls on the rough; gait 1: safe and good on the rough; gait 2
    # behind gait 1 everywhere; gait 3 slow but never falls (as gait 1: behind it).
    dist = np.array([np.where(flat, 2000.0, 500.0), np.where(flat, 1200.0, 1100.0),
                     np.where(flat, 1100.0, 1000.0), np.full(8, 300.0)])
    fell = np.array([~flat, np.zeros(8, bool), np.zeros(8, bool), np.zeros(8, bool)])
    assert evolve.pool_front(dist, fell, kinds).tolist() == [0, 1]
    fell[1, 1] = True  # gait 1 now falls once on the rough: gait 2 and 3 join the front
    assert evolve.pool_front(dist, fell, kinds).tolist() == [0, 1, 2]


def test_screening_cuts_the_pool_to_its_front_and_records_every_gait(monkeypatch):
    kinds = np.array([evolve.KINDS[i % 4] for i in range(8)])
    flat = kinds == "flat"
    d = {0: np.where(flat, 2000.0, 400.0), 1: np.full(8, 1000.0), 2: np.full(8, 900.0)}
    f = {0: ~flat, 1: np.zeros(8, bool), 2: np.zeros(8, bool)}

    class _Study:
        seconds, families = 10.0, ("crawl", "trot")

        def models(self, seed, count):
            assert seed == evolve.SCREEN_SEED and count == 8
            return [None] * count, {"kind": kinds}

    def alone(st, pool, fam, models):
        for i in range(len(pool)):
            yield i, st.families[fam[i]], _Measures(d[i] / 10.0, f[i], np.zeros(8), np.zeros(8))

    monkeypatch.setattr(evolve, "alone", alone)
    pool = np.arange(21, dtype=np.float32).reshape(3, 7)
    lines = []
    kept, fam, rows = evolve.screen_pool(_Study(), pool, np.array([1, 0, 0]), 8, lines.append)
    assert kept.tolist() == pool[:2].tolist() and fam.tolist() == [1, 0]
    assert [r["kept"] for r in rows] == [True, True, False] and rows[0]["family"] == "trot"
    assert rows[2]["distance_mm"] == pytest.approx(900.0) and rows[0]["falls"] == 6
    assert "kept its own front" in lines[0]
    d[1] = np.full(8, 100.0)  # gait 0 now beats gait 1 on the rough; 1 and 2 tie on nothing
    d[2] = np.full(8, 50.0)
    f[0] = np.zeros(8, bool)
    with pytest.raises(ValueError, match="--screen-worlds"):
        evolve.screen_pool(_Study(), pool, np.array([1, 0, 0]), 8)
