"""Turning gaits (docs/closed-loop.md, "Turning gaits"): the turn_rate objective's sign, the
blend supervisor's command, a short `steer turn` end to end, the course's measures, bad input.
Physical relations with margins, no float goldens (XLA's floats differ between CPUs)."""

import json

import numpy as np
import pytest

from mjx_gait import steer
from mjx_gait.loop import course, measures, simulator, turning as app_turning
from mjx_gait.sim import genome, objectives
from mjx_gait.loop import closedloop, supervisors as sv, blend as turning
from mjx_gait.loop.options import STEER_GENOME

STRAIGHT = genome.parse_genome(STEER_GENOME)
TURN = np.array([40, 25, 70, 10, -15, 15, 9], np.float32)


def test_turn_rate_is_the_signed_yaw_rate_maximised():
    spec = objectives.REGISTRY["turn_rate"]
    assert (spec.unit, spec.direction, spec.sign) == ("deg/s", "max", -1.0)
    assert objectives.REGISTRY["yaw_rate"].direction == "min"  # unchanged: |yaw rate|
    t = np.arange(201) * 0.03
    for rate in (12.0, -7.0):
        yaw = np.radians(rate) * t
        quat = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], -1)
        m = objectives.Measures(*[np.zeros(())] * len(objectives.Measures._fields))._replace(
            yaw_rate=objectives.yaw_rate_deg_s(quat, 0.03))
        turn, absolute = np.asarray(objectives.stack(m, ("turn_rate", "yaw_rate")))
        assert turn == pytest.approx(rate, abs=1e-3) and absolute == pytest.approx(abs(rate),
                                                                                   abs=1e-3)


def test_a_left_steered_crawl_turns_left_and_its_mirror_right():
    cs, t = simulator.shared(3.0)
    r = app_turning.measure(cs, t, "crawl", np.stack([STRAIGHT] * 3),
                            np.array([1.0, turning.mirror(1.0), 0.0], np.float32))
    left, right, straight = r["turn_rate_deg_s"]
    assert not r["fallen"].any()
    # 6 s in docs/closed-loop.md: about +-5 deg/s around a drift of -1 (3 s here: +3.7 / -2.6
    # around -1.2 on one CPU)
    assert left > 1.5 and right < -1.0, r["turn_rate_deg_s"]
    assert left - straight > 1.0 and straight - right > 0.7 and left - right > 3.0
    # the path speed of a walking gait: positive, near its +x velocity while it turns slowly
    assert np.all(r["path_speed_mm_s"] > 20)
    assert abs(r["path_speed_mm_s"][2] - r["velocity_mm_s"][2]) < 15


def _sensed(yaw):
    z = np.zeros((), np.float32)
    return closedloop.Sensed(z, z, np.float32(yaw), np.zeros(3, np.float32),
                             np.ones(4, bool), np.zeros(2, np.float32),
                             np.zeros(3, np.float32), z)


def test_the_blend_is_the_straight_gait_at_u_0_and_the_turning_gait_or_its_mirror_at_1():
    p0 = sv.heading_params(STRAIGHT[None], 0.0, kp=0.05)
    p = {k: v[0] for k, v in turning.blend_params(p0, TURN, 0.7).items()}
    sup = turning.BLEND_HEADING
    st = sup.init(p)
    for yaw, u in ((0.0, 0.0), (-90.0, 1.0), (90.0, -1.0)):  # heading error 0, +90, -90 deg
        _, cmd = sup.step(p, st, _sensed(yaw))
        want = STRAIGHT if u == 0 else TURN
        np.testing.assert_array_equal(np.asarray(cmd.genome), want)
        assert float(cmd.steer) == pytest.approx(0.7 * u)
    # between: the genes on the segment, feasible; the steer u s_turn, the mirror's opposite
    for u in (0.25, -0.6):
        cmd = turning.blend_command(p, u)
        np.testing.assert_allclose(np.asarray(cmd.genome), STRAIGHT + abs(u) * (TURN - STRAIGHT),
                                   rtol=1e-6)
        assert bool(genome.is_feasible(np.asarray(cmd.genome)))
        assert float(cmd.steer) == pytest.approx(0.7 * u)
    # the waypoint blend uses the same PI through its line-of-sight guidance
    pw = sv.waypoint_params(STRAIGHT[None], [[0, 0], [1, 0]])
    pw = {k: v[0] for k, v in turning.blend_params(pw, TURN, 0.7).items()}
    _, cmd = turning.BLEND_WAYPOINTS.step(pw, turning.BLEND_WAYPOINTS.init(pw), _sensed(0.0))
    np.testing.assert_array_equal(np.asarray(cmd.genome), STRAIGHT)


def test_before_is_the_waypoint_pi_on_the_straight_gait_bit_for_bit():
    cs, t = simulator.shared(0.6)
    path = measures.square(0.5)
    g = STRAIGHT[None]
    p = sv.waypoint_params(g, path, kp=0.05, ki=0.005, sample_s=t.sample_period_s)
    a, la = cs.rollout(sv.WAYPOINTS, closedloop.LoopOptions(), g, p)
    b, lb = cs.rollout(turning.BLEND_WAYPOINTS, closedloop.LoopOptions(), g,
                       turning.blend_params(p, g, 1.0))
    assert np.array_equal(a, b)  # the same CPU, two programs: the command is (straight, u)
    np.testing.assert_array_equal(la["cmd_steer"], lb["cmd_steer"])


def test_a_short_search_runs_end_to_end_and_its_file_loads(tmp_path, capsys):
    out = tmp_path / "turn.json"
    argv = ["turn", "--family", "crawl", "--population", "4", "--generations", "2",
            "--seconds", "1", "--speed-mm-s", "0", "--out", str(out)]
    assert steer.main(argv) == 0
    text = capsys.readouterr().out
    assert "crawl: front of 8 evaluations" in text and f"wrote {out}" in text
    data = json.loads(out.read_text())
    e = data["gaits"]["crawl"]
    assert e["evaluations"] == 8 and e["front"]
    for r in e["front"]:
        assert bool(genome.is_feasible(np.asarray(r["genome"], np.float32)))
        assert 0 <= r["steer"] <= 1
    if e["chosen"] is not None:  # the best turner at >= 0 mm/s
        g, s, straight = course.load_gaits(out)["crawl"]
        assert e["chosen"]["path_speed_mm_s"] >= 0 and 0 <= s <= 1
        assert e["chosen"]["turn_rate_deg_s"] >= max(
            r["turn_rate_deg_s"] for r in e["front"] if r["path_speed_mm_s"] >= 0) - 1e-6
        np.testing.assert_array_equal(straight, STRAIGHT)
        assert set(e["check"]) >= {"straight s=0", "turning +s", "turning -s"}
    # nothing overwritten without --force: one line, exit 2
    assert steer.main(argv) == 2
    assert "exists (use --force" in capsys.readouterr().err


def test_the_chosen_gait_is_the_best_turner_at_or_above_the_speed_and_did_not_fall():
    obj = np.array([[12.0, 40.0], [9.0, 60.0], [11.0, 80.0], [7.0, 120.0], [15.0, 90.0]])
    fallen = np.array([False, False, False, False, True])
    x = np.zeros((5, 8))
    assert app_turning.choose(x, obj, fallen, 50.0) == 2
    assert app_turning.choose(x, obj, fallen, 0.0) == 0
    assert app_turning.choose(x, obj, fallen, 100.0) == 3
    assert app_turning.choose(x, obj, fallen, 130.0) is None
    # by radius v / w: 191, 382, 417, 982 mm (the fallen one out): at >= 50 mm/s the second
    assert app_turning.choose(x, obj, fallen, 50.0, by="radius") == 1
    np.testing.assert_allclose(app_turning.radius_mm([12.0, -3.0], [40.0, 50.0]),
                               [40.0 / np.radians(12.0), np.inf])
    front = app_turning.front_rows(x + np.arange(5)[:, None], obj, fallen, {
        "left": obj[:, 0], "right": -obj[:, 0], "vibration": np.zeros(5)})
    assert [r["path_speed_mm_s"] for r in front] == [40.0, 80.0, 120.0]  # by speed


def test_the_blend_profile_of_the_identity_blend_is_the_steering_of_the_straight_gait():
    prof = course.blend_profile("crawl", STRAIGHT, STRAIGHT, 1.0, seconds=1.0,
                                     us=(-1.0, 0.0, 1.0))
    cs, t = simulator.shared(1.0)
    m = app_turning.measure(cs, t, "crawl", np.stack([STRAIGHT] * 3),
                            np.array([-1.0, 0.0, 1.0], np.float32))
    np.testing.assert_allclose(prof["turn_rate_deg_s"], m["turn_rate_deg_s"], atol=1e-3)
    assert prof["u"] == [-1.0, 0.0, 1.0] and not any(prof["fallen"])


def test_turn_space_repairs_the_genes_and_clips_s():
    sp = app_turning.turn_space()
    x = np.array([[90, -5, 200, 80, 50, -50, 30, 1.7], [10, 10, 30, 0, 0, 0, 5, -0.2]],
                 np.float32)
    y = np.asarray(sp.repair(x))
    assert np.all(genome.is_feasible(y[:, :7]))
    np.testing.assert_array_equal(y[:, 7], [1.0, 0.0])


def test_cross_track_and_time_on_a_known_polyline():
    path = np.array([[0, 0], [1, 0], [1, 1]], np.float32)
    k = 101
    # 50 mm left of the first side, then 20 mm right of the second, reaching the end
    first = np.stack([np.linspace(0, 0.9, k), np.full(k, 0.05)], 1)
    second = np.stack([np.full(k, 1.02), np.linspace(0.1, 0.95, k)], 1)
    xy = np.concatenate([first, second])
    ct = measures.cross_track_mm(xy, path)
    np.testing.assert_allclose(ct[:k], 50.0, atol=1e-3)
    np.testing.assert_allclose(ct[k + 5:], 20.0, atol=1e-3)
    index = np.r_[np.zeros(k), np.ones(k - 1)]  # after each sample's step
    res, kk = measures.path_measures(xy, index, path, 100.0, 0.03)
    end = np.flatnonzero(np.linalg.norm(xy[1:] - path[-1], axis=1) < 0.1)[0]
    assert res["time_s"] == pytest.approx((end + 1) * 0.03) and kk == end + 2
    assert 20 < res["cross_track_mean_mm"] < 50 and res["cross_track_max_mm"] == pytest.approx(
        50.0, abs=1e-3)
    res, _ = measures.path_measures(xy[:k], index[:k - 1], path, 100.0, 0.03)
    assert res["time_s"] is None  # the end never reached


def test_corner_miss_is_the_closest_approach_to_each_corner():
    path = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    xy = np.array([[0, 0], [0.9, 0.0], [0.95, 0.5], [0.5, 1.3]], np.float32)
    miss = measures.corner_miss_mm(xy, path)
    assert miss == pytest.approx([100.0, np.hypot(50, 500)], rel=1e-5)


def test_path_speed_on_a_circle_with_sway_and_backward():
    dt, w, r = 0.03, np.radians(20.0), 0.5
    t = np.arange(400) * dt
    yaw = w * t
    sway = 0.01 * np.sin(2 * np.pi * t / 1.2)  # one gait period 1.2 s = 40 samples
    xy = np.stack([(r + sway) * np.sin(yaw), r - (r + sway) * np.cos(yaw)], 1)
    v = measures.path_speed_mm_s(xy, np.degrees(yaw), 40, dt)
    assert v == pytest.approx(1e3 * w * r, rel=0.02)
    # the same track the other way round, the robot facing as before: walking backward
    back = measures.path_speed_mm_s(xy[::-1], np.degrees(yaw[::-1]), 40, dt)
    assert back == pytest.approx(-1e3 * w * r, rel=0.02)


def test_bad_input_is_one_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="s_turn"):
        turning.blend_params(sv.heading_params(STRAIGHT[None], 0.0), TURN, 1.5)
    with pytest.raises(SystemExit):
        steer.main(["turn", "--family", "crawl,hop"])
    assert "argument --family: unknown gait family 'hop'" in capsys.readouterr().err
    for argv in (["turn", "--population", "1"], ["turn", "--speed-mm-s", "-3"],
                 ["course", "--course", "circle"], ["turn", "--family", "crawl,crawl"]):
        with pytest.raises(SystemExit):
            steer.main(argv)
        assert "error: argument" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        steer.main(["turn", "--choose", "fastest"])
    assert "argument --choose" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": app_turning.FORMAT, "settings": {"straight": [
        30, 30, 40, 10, -5, 10, 8]}, "gaits": {"crawl": {"chosen": {"genome": [1] * 7,
                                                                    "steer": 0.5}}}}))
    cases = [(["course", "--turning", str(tmp_path / "none.json")], "no such file"),
             (["course", "--run", "after"], "--turning: needed"),
             (["course", "--turning", str(bad)], "--turning: " + str(bad))]
    cases += [(["course", "--run", "before", "--family", "crawl,walk", "--clip",
                str(tmp_path / "c.webp")], "--clip: one family at a time"),
              (["course", "--run", "before", "--clip", str(tmp_path / "c.txt")], "c.txt")]
    (tmp_path / "x.json").write_text("{")
    cases.append((["course", "--turning", str(tmp_path / "x.json")], "not a JSON file"))
    for argv, msg in cases:
        assert steer.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and len(err.splitlines()) == 1, err


# --- turning that holds (issue 42): the blend's middle and several seeds ----------------------

LEVELS = (0.25, 0.5, 0.75, 1.0)


def test_blend_runs_are_the_course_blend_at_each_level_and_its_mirror():
    x = np.array([np.append(TURN, 0.6), np.append(STRAIGHT, 0.2)], np.float32)  # C = 2
    g, s = app_turning.blend_runs(x, STRAIGHT, LEVELS)
    assert g.shape == (16, 7) and s.shape == (16,)  # 2 K C, level-major, then the mirrors
    p = {"genome": STRAIGHT, "turning": TURN, "s_turn": np.float32(0.6)}
    for k, u in enumerate(LEVELS):
        for sign, j in ((1, 2 * k), (-1, 2 * (k + len(LEVELS)))):
            cmd = turning.blend_command(p, sign * u)  # the course's command at u
            np.testing.assert_allclose(g[j], np.asarray(cmd.genome), rtol=1e-6)
            assert s[j] == pytest.approx(float(cmd.steer))
    # the default level (1,): the candidate itself at +s and -s, as before the option
    g1, s1 = app_turning.blend_runs(x, None)
    np.testing.assert_array_equal(g1, np.concatenate([x[:, :7], x[:, :7]]))
    np.testing.assert_array_equal(s1, np.concatenate([x[:, 7], -x[:, 7]]))


def test_a_gait_that_turns_only_at_full_blend_scores_below_a_proportional_one():
    """Scored at every level the proportional turner (10 u deg/s each way) keeps 10 deg/s;
    the one that turns only at u = 1 (10 deg/s there, ~0 below) scores its weak middle; at
    the default level (1,) the two tie, which is what the option fixes."""
    rate = {"proportional": lambda u: 10.0 * u, "full only": lambda u: 10.0 * (u == 1.0)}
    turn = np.array([[f(u) for u in LEVELS] for f in rate.values()]).T  # (K, C)
    turn = np.concatenate([turn, -turn]).ravel()  # +u (left), then the mirrors (right)
    speed = np.full(turn.shape, 60.0)
    weak, slow, per_u = app_turning.blend_scores(turn, speed, LEVELS)
    assert weak == pytest.approx([10.0, 0.0]) and slow == pytest.approx([60.0, 60.0])
    assert per_u.shape == (4, 2) and per_u[:, 0] == pytest.approx([2.5, 5.0, 7.5, 10.0])
    top = turn.reshape(2, 4, 2)[:, -1].ravel()  # the u = 1 runs only: today's score
    weak1, _, _ = app_turning.blend_scores(top, np.full(4, 60.0))
    assert weak1 == pytest.approx([10.0, 10.0])
    # a one-sided turner (drifts: +12 left, only -2 right at every u) scores its weak side
    one = np.concatenate([np.full(4, 12.0) * LEVELS, np.full(4, -2.0) * LEVELS])
    assert app_turning.blend_scores(one, np.full(8, 60.0), LEVELS)[0] == pytest.approx([2.0])


def test_the_search_runs_every_level_and_scores_the_weakest(monkeypatch):
    """search_family with blend_u: each batch holds every candidate at every level and its
    mirror (the steers u s and -u s), and the turn objective is blend_scores' of them (a fake
    measure: a gait turning only at full blend, so every candidate scores 0 deg/s)."""
    seen = []

    def fake(cs, t, family, genomes, steers, gain):
        seen.append(np.asarray(steers))
        n = len(steers)
        c = n // 4  # levels (0.5, 1): +0.5, +1, -0.5, -1; turning at u = 1 only
        turn = np.zeros(n, np.float32)
        turn[c:2 * c], turn[3 * c:] = 8.0, -8.0
        return {"turn_rate_deg_s": turn, "path_speed_mm_s": np.full(n, 50.0, np.float32),
                "vibration_g": np.zeros(n, np.float32), "fallen": np.zeros(n, bool)}

    monkeypatch.setattr(app_turning, "measure", fake)
    monkeypatch.setattr(simulator, "shared", lambda seconds, robot=None: (None, None))
    x, obj, fallen, extra = app_turning.search_family(
        "crawl", 1.0, 4, 2, seed=0, log=None, straight=STRAIGHT, blend_u=(0.5, 1.0))
    assert len(x) == 8 and obj.shape == (8, 2) and not fallen.any()
    for steers in seen:
        c = len(steers) // 4
        sc = -steers[3 * c:]  # the candidates' s (minus the mirror at u = 1)
        assert ((sc >= 0) & (sc <= 1)).all()
        np.testing.assert_allclose(steers, np.concatenate([0.5 * sc, sc, -0.5 * sc, -sc]),
                                   rtol=1e-6)
    np.testing.assert_allclose(obj[:, 0], 0.0, atol=1e-6)  # its middle does not turn
    assert extra["levels"].shape == (8, 2) and (extra["left"] > 0).all()


def test_over_seeds_reports_the_chosen_gaits_mean_and_spread(monkeypatch, tmp_path):
    """--seeds 3: the search again at seed + 1, seed + 2 (a fake search whose best turner
    turns 10, 12, 14 deg/s): mean 12, sample sd 2, each seed's chosen gait listed."""
    from mjx_gait.loop.options import TurnOptions
    calls = []

    def fake(family, seconds, population, generations, seed=0, gain=0.5, log=print,
             curvature=False, straight=None, blend_u=(1.0,), robot=None):
        calls.append((seed, blend_u))
        x = np.array([np.append(STRAIGHT, 0.5)] * 2, np.float32)
        obj = np.array([[10.0 + 2 * seed, 60.0], [30.0, 10.0]])  # the second too slow
        return x, obj, np.zeros(2, bool), {}

    monkeypatch.setattr(app_turning, "search_family", fake)
    opts = TurnOptions(seeds=3, seed=0, blend_u=(0.5, 1.0), out=str(tmp_path / "t.json"))
    first = {"genome": list(STRAIGHT), "steer": 0.5, "turn_rate_deg_s": 10.0,
             "path_speed_mm_s": 60.0}
    out = app_turning.over_seeds(opts, "crawl", first, STRAIGHT, log=lambda s: None)
    assert calls == [(1, (0.5, 1.0)), (2, (0.5, 1.0))]
    assert [r["seed"] for r in out["seeds"]] == [0, 1, 2] and out["found"] == 3
    assert out["turn_rate_deg_s"]["mean"] == pytest.approx(12.0)
    assert out["turn_rate_deg_s"]["std"] == pytest.approx(2.0)
    assert out["path_speed_mm_s"] == {"mean": 60.0, "std": 0.0}
    none = app_turning.over_seeds(TurnOptions(seeds=1), "crawl", None, STRAIGHT,
                                  log=lambda s: None)
    assert none["found"] == 0 and none["turn_rate_deg_s"] == {"mean": None, "std": None}


def test_blend_levels_and_seeds_are_checked_in_one_line(capsys):
    for argv in (["turn", "--blend-u", "0,1"], ["turn", "--blend-u", "1.5"],
                 ["turn", "--seeds", "0"]):
        with pytest.raises(SystemExit):
            steer.main(argv)
        err = capsys.readouterr().err.strip()
        assert "error: argument --" in err and err.splitlines()[-1].count("argument") == 1, err


@pytest.mark.slow
def test_a_search_over_blend_levels_and_two_seeds_end_to_end(tmp_path, capsys):
    out = tmp_path / "turn.json"
    assert steer.main(["turn", "--family", "crawl", "--population", "4", "--generations", "1",
                       "--seconds", "1", "--speed-mm-s", "0", "--blend-u", "0.5,1",
                       "--seeds", "2", "--out", str(out)]) == 0
    assert "crawl: over 2 seeds" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["settings"]["blend_u"] == [0.5, 1.0] and data["settings"]["seeds"] == 2
    e = data["gaits"]["crawl"]
    assert [r["seed"] for r in e["over_seeds"]["seeds"]] == [0, 1]
    if e["chosen"] is not None:
        b = e["chosen"]["blend_turn_deg_s"]
        assert set(b) == {"0.5", "1"}
        # the objective: the weakest of turn / u over the levels
        assert e["chosen"]["turn_rate_deg_s"] == pytest.approx(min(b["0.5"] / 0.5, b["1"]),
                                                               abs=2e-3)
        assert e["over_seeds"]["seeds"][0]["turn_rate_deg_s"] == e["chosen"]["turn_rate_deg_s"]
    course.load_gaits(out)  # the course still reads the file
