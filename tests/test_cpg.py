"""Tests of mjx_gait.sim.cpg: the Hopf CPG's crawl gait and its joint-target map (docs/design.md#the-cpg).

The gait checks run one vmapped, jitted batch of 16 random feasible genomes (docs/design.md#the-problem, eq. 4),
w_sw spread over 1..12 rad/s with both ends included, for 40 s at 1 ms: at least three lift-offs
per leg at w_sw = 1 (period ~12.4 s), ~38 at w_sw = 12. Events are timed by linear
interpolation of z between samples.
"""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_gait.sim import cpg

DT_S = 1e-3
DURATION_S = 40.0
NUM_GENOMES = 16
FORE, HIND = (0, 1), (2, 3)  # leg indices (LF, RF), (LH, RH)
HIP, KNEE = 0, 1


def sample_genomes(rng, w_sw):
    """Feasible genomes (len(w_sw), 7): A in [5, 60], then O and K uniform in their eq. 4 ranges."""
    n = len(w_sw)
    a = rng.uniform(5.0, 60.0, (n, 2))
    a[0], a[-1] = 60.0, 5.0  # the widest and the narrowest amplitudes
    o_fl = rng.uniform(-40.0 + a[:, 0] / 2, 20.0 - a[:, 0] / 2)
    o_hl = rng.uniform(-20.0 + a[:, 1] / 2, 40.0 - a[:, 1] / 2)
    k_fl = rng.uniform(-o_fl + a[:, 0] / 2 + 20.0, -o_fl + a[:, 0] / 2 + 50.0)
    k_hl = rng.uniform(-o_hl + a[:, 1] / 2 - 5.0, -o_hl + a[:, 1] / 2 + 40.0)
    return np.stack([a[:, 0], a[:, 1], k_fl, k_hl, o_fl, o_hl, np.asarray(w_sw)], 1).astype(
        np.float32
    )


def leg_params(genome):
    """Per-leg (A, K, O) arrays (4,) and hip sign from a genome; fore legs use the FL genes."""
    g = np.asarray(genome, np.float64)
    pair = np.array([0, 0, 1, 1])
    return g[0:2][pair], g[2:4][pair], g[4:6][pair], np.array([1.0, 1.0, -1.0, -1.0])


def crossing_times(z, downward):
    """Times, in steps, at which z (n,) crosses 0 downward (lift-off) or upward (touch-down)."""
    stance = z >= 0
    idx = np.nonzero(stance[:-1] & ~stance[1:] if downward else ~stance[:-1] & stance[1:])[0] + 1
    z0, z1 = z[idx - 1].astype(np.float64), z[idx].astype(np.float64)
    return idx - 1 + z0 / (z0 - z1)


def gait_events(z):
    """Lift-off and touch-down times (steps) per leg of one trajectory's z (n, 4)."""
    lift = [crossing_times(z[:, i], True) for i in range(4)]
    touch = [crossing_times(z[:, i], False) for i in range(4)]
    return lift, touch


def duty_factors(lift, touch):
    """Duty factor of each complete cycle (lift-off to lift-off) of one leg, (num_cycles,)."""
    out = []
    for a, b in zip(lift[:-1], lift[1:]):
        td = touch[(touch > a) & (touch < b)]
        assert len(td) == 1, "exactly one touch-down per cycle"
        out.append(1.0 - (td[0] - a) / (b - a))
    return np.array(out)


def lift_off_lags(lift, cycle):
    """Lags (fraction of LF's cycle ``cycle``) of the next lift-off of every leg after LF's."""
    a, b = lift[0][cycle], lift[0][cycle + 1]
    lags = np.zeros(4)
    for i in (1, 2, 3):
        later = lift[i][lift[i] >= a]
        lags[i] = (later[0] - a) / (b - a)
    return lags


@functools.partial(jax.jit, static_argnames=("duration_s",))
def _states_and_targets(genomes, duration_s):
    def one(g):
        return cpg.oscillator_states(g, duration_s), cpg.joint_targets(g, duration_s)

    return jax.vmap(one)(genomes)


@pytest.fixture(scope="module")
def gait():
    """One batch: genomes (16, 7), states and targets (16, 40000, 4, 2), events per genome."""
    genomes = sample_genomes(np.random.default_rng(7), np.linspace(1.0, 12.0, NUM_GENOMES))
    states, targets = jax.device_get(_states_and_targets(jnp.asarray(genomes), DURATION_S))
    events = [gait_events(states[k, :, :, 1]) for k in range(NUM_GENOMES)]
    return genomes, states, targets, events


def nominal_period_steps(genome):
    return 4.0 * math.pi / float(genome[6]) / DT_S


def test_constants():
    assert (cpg.ALPHA, cpg.B, cpg.BETA) == (10.0, 50.0, 0.75)
    assert cpg.COUPLING_C == 0.02
    assert cpg.PHASES == (0.0, 0.5, 0.75, 0.25)
    assert cpg.KNEE_SWING_DEG == 30.0
    assert cpg.LEGS == ("LF", "RF", "LH", "RH") and cpg.JOINTS == ("hip", "knee")
    # 4 pi / 1 rad/s = 12.566 s
    np.testing.assert_allclose(cpg.nominal_period(1.0), 12.566370614359172, rtol=1e-6)


def test_shapes_one_row_per_dt():
    g = jnp.asarray(sample_genomes(np.random.default_rng(0), [3.0])[0])

    def shape(f):
        return jax.eval_shape(f, g).shape

    assert shape(lambda g: cpg.joint_targets(g, 12.0)) == (12000, 4, 2)
    assert shape(lambda g: cpg.joint_targets(g, 12.0, 4e-3)) == (3000, 4, 2)
    assert shape(lambda g: cpg.oscillator_states(g, 0.3, 1e-3)) == (300, 4, 2)
    batch = jnp.stack([g, g, g])
    # ceil(250 / 4) = 63 rows: rows 0, 4, ..., 248 of the 1 ms trajectory
    assert jax.eval_shape(lambda b: cpg.batch_joint_targets(b, 0.25, 1e-3, 4), batch).shape == (
        3,
        63,
        4,
        2,
    )


def test_bad_inputs_are_clear_errors():
    g = jnp.asarray(sample_genomes(np.random.default_rng(0), [3.0])[0])
    with pytest.raises(ValueError, match="shape"):
        cpg.joint_targets(g[:6], 1.0)
    with pytest.raises(ValueError, match="shorter than one step"):
        cpg.joint_targets(g, 1e-4)
    with pytest.raises(ValueError, match="stride"):
        cpg.batch_joint_targets(g[None], 1.0, 1e-3, 0)
    with pytest.raises(ValueError, match=r"\(N, 7\)"):
        cpg.batch_joint_targets(g, 1.0)


@pytest.mark.xla_sensitive
def test_targets_are_the_sony_sign_map_of_the_states(gait):
    genomes, states, targets, _ = gait
    for k in range(NUM_GENOMES):
        amp, knee0, offset, sign = leg_params(genomes[k])
        x, z = states[k, :, :, 0], states[k, :, :, 1]
        np.testing.assert_allclose(targets[k, :, :, HIP], offset + sign * amp / 2 * x, atol=1e-4)
        # the default knee rule ("amplitude"): flexion A / 2 at mid-swing
        assert cpg.KNEE_LIFT == "amplitude"
        np.testing.assert_allclose(
            targets[k, :, :, KNEE], knee0 + amp / 2 * np.maximum(-z, 0.0), atol=1e-4
        )


def test_output_map_golden_points():
    g = jnp.array([40.0, 30.0, 35.0, 10.0, -5.0, 12.0, 6.0])
    # x = 1, z = 0 on every leg: fore hip -5 + 40/2 = 15, hind 12 - 30/2 = -3; knees K (stance)
    out = cpg.states_to_targets(jnp.tile(jnp.array([1.0, 0.0]), (4, 1)), g)
    np.testing.assert_allclose(out, [[15, 35], [15, 35], [-3, 10], [-3, 10]], atol=1e-5)
    # x = 0, z = -1 (mid-swing): hips at O; knees K + A / 2 (fore 40 / 2, hind 30 / 2) ...
    mid = jnp.tile(jnp.array([0.0, -1.0]), (4, 1))
    out = cpg.states_to_targets(mid, g)
    np.testing.assert_allclose(out, [[-5, 55], [-5, 55], [12, 25], [12, 25]], atol=1e-5)
    # ... or K + 30 with the fixed rule, K + 20 when asked
    out = cpg.states_to_targets(mid, g, knee_lift="fixed")
    np.testing.assert_allclose(out, [[-5, 65], [-5, 65], [12, 40], [12, 40]], atol=1e-5)
    out = cpg.states_to_targets(mid, g, 20.0, knee_lift="fixed")
    np.testing.assert_allclose(out[:, KNEE], [55, 55, 30, 30], atol=1e-5)
    with pytest.raises(ValueError, match="knee_lift"):
        cpg.states_to_targets(mid, g, knee_lift="both")


_map_jit = jax.jit(cpg.states_to_targets)


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(0.0, 2 * math.pi),
    radius=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_targets_stay_in_the_genome_envelope(angle, radius, seed):
    rng = np.random.default_rng(seed)
    genome = sample_genomes(rng, [rng.uniform(1.0, 12.0)])[0]
    u = radius * np.array([math.cos(angle), math.sin(angle)], np.float32)
    out = np.asarray(_map_jit(jnp.tile(jnp.asarray(u), (4, 1)), jnp.asarray(genome)))
    amp, knee0, offset, _ = leg_params(genome)
    assert np.all(np.abs(out[:, HIP] - offset) <= amp / 2 + 1e-4)
    assert np.all(out[:, KNEE] >= knee0 - 1e-4)
    assert np.all(out[:, KNEE] <= knee0 + amp / 2 + 1e-4)


def test_hip_peak_to_peak_is_amplitude(gait):
    genomes, _, targets, events = gait
    for k in range(NUM_GENOMES):
        amp, _, _, _ = leg_params(genomes[k])
        lift, _ = events[k]
        for i in range(4):
            a, b = int(lift[i][0]), int(lift[i][-1])
            hip = targets[k, a:b, i, HIP]
            assert abs(hip.max() - hip.min() - amp[i]) <= 0.05 * amp[i], (k, i)


def test_hip_mean_is_offset(gait):
    genomes, _, targets, events = gait
    for k in range(NUM_GENOMES):
        amp, _, offset, _ = leg_params(genomes[k])
        lift, _ = events[k]
        for i in range(4):
            a, b = int(round(lift[i][0])), int(round(lift[i][-1]))  # whole cycles
            mean = targets[k, a:b, i, HIP].mean(dtype=np.float64)
            assert abs(mean - offset[i]) <= 1.0 + 0.08 * amp[i] / 2, (k, i)


@pytest.mark.xla_sensitive
def test_period_is_four_pi_over_w_sw(gait):
    genomes, _, _, events = gait
    for k in range(NUM_GENOMES):
        lift, _ = events[k]
        for i in range(4):
            periods = np.diff(lift[i])
            assert len(periods) >= 2
            np.testing.assert_allclose(periods, nominal_period_steps(genomes[k]), rtol=0.05)


@pytest.mark.xla_sensitive
def test_duty_factor_is_three_quarters(gait):
    _, _, _, events = gait
    for k in range(NUM_GENOMES):
        lift, touch = events[k]
        for i in range(4):
            np.testing.assert_allclose(duty_factors(lift[i], touch[i]), cpg.BETA, atol=0.05)


@pytest.mark.xla_sensitive
def test_lift_off_order_lf_rh_rf_lh(gait):
    _, _, _, events = gait
    for k in range(NUM_GENOMES):
        lift, _ = events[k]
        for cycle in range(len(lift[0]) - 1):
            # LF 0, then RH 1/4, RF 1/2, LH 3/4 of LF's cycle
            np.testing.assert_allclose(lift_off_lags(lift, cycle), cpg.PHASES, atol=0.05)


@pytest.mark.xla_sensitive
def test_starts_phase_locked(gait):
    """The first cycle already meets the gait checks, and matches the last one closely."""
    genomes, _, _, events = gait
    for k in range(NUM_GENOMES):
        lift, touch = events[k]
        period = nominal_period_steps(genomes[k])
        # the first lift-off of every leg, from row 0 on: lags to LF's first, mod one period
        first = np.array([lift[i][0] for i in range(4)])
        lags = np.mod(first - first[0], np.diff(lift[0])[0]) / np.diff(lift[0])[0]
        np.testing.assert_allclose(lags, cpg.PHASES, atol=0.05)
        np.testing.assert_allclose(lift_off_lags(lift, 0), cpg.PHASES, atol=0.05)
        last_cycle = len(lift[0]) - 2
        np.testing.assert_allclose(
            lift_off_lags(lift, 0), lift_off_lags(lift, last_cycle), atol=0.005
        )
        for i in range(4):
            duty = duty_factors(lift[i], touch[i])
            assert abs(duty[0] - cpg.BETA) <= 0.05
            assert abs(duty[0] - duty[-1]) <= 0.005
            periods = np.diff(lift[i])
            assert abs(periods[0] - periods[-1]) <= 0.005 * period


def test_stance_moves_every_paw_backward(gait):
    """Sony signs: in stance (z >= 0) the fore hip angle falls and the hind hip angle rises."""
    genomes, states, targets, events = gait
    for k in range(NUM_GENOMES):
        amp, _, offset, _ = leg_params(genomes[k])
        lift, touch = events[k]
        z = states[k, :, :, 1]
        stance_step = cpg.stance_mask(z[:-1]) & cpg.stance_mask(z[1:])
        step = np.diff(targets[k, :, :, HIP].astype(np.float64), axis=0)
        for i in range(4):
            backward = -step[:, i] if i in FORE else step[:, i]
            assert np.all(backward[stance_step[:, i]] >= -5e-5 * amp[i]), (k, i)
            assert backward[~stance_step[:, i]].mean() < 0  # swing brings the paw forward
            # over a whole stance the paw sweeps back by ~A: touch-down forward, lift-off back
            td = touch[i][0]
            lo = lift[i][lift[i] > td][0]
            hip_td, hip_lo = targets[k, int(round(td)), i, HIP], targets[k, int(round(lo)), i, HIP]
            sweep = (hip_td - hip_lo) if i in FORE else (hip_lo - hip_td)
            assert 0.9 * amp[i] <= sweep <= 1.05 * amp[i], (k, i)


def test_knee_is_k_in_stance_and_flexed_in_swing(gait):
    genomes, states, targets, _ = gait
    for k in range(NUM_GENOMES):
        amp, knee0, _, _ = leg_params(genomes[k])
        z = states[k, :, :, 1]
        knee = targets[k, :, :, KNEE]
        stance = cpg.stance_mask(z)
        for i in range(4):
            k0 = np.float32(knee0[i])
            assert np.all(knee[stance[:, i], i] == k0), (k, i)
            assert np.all(knee[~stance[:, i], i] >= k0)
            if amp[i] > 1e-3:
                assert np.all(knee[z[:, i] < -1e-4, i] > k0)
            # peak flexion at mid-swing, z ~ -1: A / 2
            assert abs(knee[:, i].max() - k0 - amp[i] / 2) <= 0.03 * amp[i] / 2 + 1e-4


def numpy_reference(w_sw, num_steps, dt_s=DT_S):
    """Independent float64 Euler of the network of docs/design.md#the-cpg, same start and transient; (n, 4, 2)."""
    phi = np.asarray(cpg.PHASES)
    p = np.mod(-phi, 1.0)  # time-phase after LF's start of stance, sharp-switch limit
    angle = np.where(p < 0.75, np.pi * p / 0.75, np.pi + np.pi * (p - 0.75) / 0.25)
    u = np.stack([np.cos(angle), np.sin(angle)], -1)

    def deriv(u):
        x, z = u[:, 0], u[:, 1]
        w = w_sw / 3.0 / (1 + np.exp(-50 * z)) + w_sw / (1 + np.exp(50 * z))  # w_st = w_sw / 3
        radial = 10 * (1 - x * x - z * z)
        du = np.stack([radial * x - w * z, radial * z + w * x], -1)
        for i in range(4):
            for j in range(4):
                th = 2 * np.pi * (phi[j] - phi[i])
                c, s = np.cos(th), np.sin(th)
                rot_uj = np.array([c * u[j, 0] - s * u[j, 1], s * u[j, 0] + c * u[j, 1]])
                du[i] += 0.02 * w_sw * (rot_uj - u[i])
        return du

    dt_transient = 4 * np.pi / w_sw / cpg.TRANSIENT_STEPS_PER_PERIOD
    for _ in range(cpg.TRANSIENT_PERIODS * cpg.TRANSIENT_STEPS_PER_PERIOD):
        u = u + dt_transient * deriv(u)
    out = []
    for _ in range(num_steps):
        out.append(u)
        u = u + dt_s * deriv(u)
    return np.array(out)


@pytest.mark.parametrize("w_sw", [1.0, 12.0])
@pytest.mark.xla_sensitive
def test_matches_numpy_reference_without_jit(w_sw):
    genome = jnp.array([30.0, 20.0, 40.0, 15.0, -5.0, 10.0, w_sw])
    states = np.asarray(cpg.oscillator_states(genome, 0.2))
    # measured 3.2e-6 with each of 5 XLA CPU flag sets (the session's; with
    # --xla_cpu_max_isa=AVX2; SSE4_2; XLA's defaults; the newer fusion emitters: each changes
    # MJX's float32 results, SSE4_2 the CPG's too; 2026-12-19, AMD EPYC): 2e-5 is 6x that
    np.testing.assert_allclose(states, numpy_reference(w_sw, 200), atol=2e-5)


@pytest.mark.xla_sensitive
def test_jit_equals_no_jit():
    genome = jnp.asarray(sample_genomes(np.random.default_rng(1), [5.0])[0])
    eager = cpg.joint_targets(genome, 0.2)
    jitted = jax.jit(cpg.joint_targets, static_argnames=("duration_s", "dt_s"))(genome, 0.2)
    # degrees; float32 rounding differs: 1.1e-5 with each of the 5 flag sets above
    np.testing.assert_allclose(eager, jitted, atol=1e-3)


@pytest.mark.slow
@pytest.mark.xla_sensitive
def test_vmap_equals_loop_and_batch_stride_subsamples():
    genomes = jnp.asarray(sample_genomes(np.random.default_rng(2), [1.0, 4.5, 12.0]))
    one = jax.jit(cpg.joint_targets, static_argnames=("duration_s", "dt_s"))
    looped = np.stack([np.asarray(one(g, 0.25)) for g in genomes])
    vmapped = np.asarray(jax.vmap(lambda g: one(g, 0.25))(genomes))
    # degrees: <= 1.9e-6 with each of the 5 flag sets of the test above (0 with AVX2 or SSE4_2)
    np.testing.assert_allclose(vmapped, looped, atol=1e-3)
    batch = np.asarray(cpg.batch_joint_targets(genomes, 0.25))
    np.testing.assert_allclose(batch, looped, atol=1e-3)
    strided = np.asarray(cpg.batch_joint_targets(genomes, 0.25, 1e-3, 4))
    assert strided.shape == (3, 63, 4, 2)  # rows 0, 4, ..., 248
    np.testing.assert_allclose(strided, batch[:, ::4], atol=1e-5)
