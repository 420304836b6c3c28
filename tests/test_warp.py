"""MuJoCo Warp through MJX (`physics.backend: warp`) against MuJoCo C.

Runs wherever warp-lang is installed (`pip install -e '.[warp]'`): on an NVIDIA GPU, or on
Warp's CPU device (this is the CPU cross-check; the first call builds Warp's kernels, ~1 min
here, cached in ~/.cache/warp after that). Skipped with the reason elsewhere.
"""

import jax
import numpy as np
import pytest

from mjx_gait.sim import model, physics, worlds
from mjx_gait.evaluate import Evaluator, make_timing, make_world_evaluate_fn

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not physics.warp_available(),
                                 reason="warp-lang not installed (pip install -e '.[warp]')")]

# the MJX-vs-C check's genomes (3 s), its MuJoCo C evaluator and its tolerances
from test_evaluate import GENOMES, SECONDS, c_eval, check_agreement  # noqa: E402, F401

@pytest.fixture(scope="module")
def warp_eval():
    return Evaluator(SECONDS, backend="warp")


#: the slow, medium, fast and fastest of those genomes: Warp's CPU device runs a batch's
#: worlds one after the other (47 s for all 8 here, ~6 s a genome), and the fastest, whose
#: shins touch the floor, is the hardest case
WARP_GENOMES = GENOMES[1:5]


def test_warp_agrees_with_mujoco_c(warp_eval, c_eval):  # noqa: F811
    """The tolerances of tests/test_evaluate.py's MJX-vs-C check (float32 against float64)."""
    check_agreement(warp_eval(WARP_GENOMES).details, c_eval(WARP_GENOMES).details)


def test_buffers_are_sized_from_the_model():
    m = model.load()
    contacts, rows = physics.contact_capacity(m)
    # the floor against every collidable geom of the robot, at least one contact each
    collidable = int(np.sum(m.geom_conaffinity[1:] | m.geom_contype[1:]))
    assert contacts >= collidable >= 4
    assert rows >= 4 * contacts


def test_a_full_contact_buffer_is_an_error_not_a_dropped_contact():
    """Buffers of a twentieth of the need: a standing robot has 4+ contacts, so the buffer
    overflows on the first step, and the rollout raises instead of losing contacts."""
    ev = Evaluator(0.1, backend="warp", options=model.PhysicsOptions(contact_buffer=0.05),
                   ramp_s=0.01, hold_s=0.0)
    with pytest.raises(Exception, match="buffer overflow"):
        jax.block_until_ready(ev(GENOMES[:2]))


def test_randomised_worlds_agree_with_mujoco_c():
    """Flat randomised worlds (friction, trunk mass, servo gain) batched in Warp's model fields
    against one MuJoCo C model per world; tests/test_worlds.py's flat tolerances."""
    timing = make_timing(1.0)
    spec = worlds.WorldSpec(count=2, friction=(0.5, 1.2), mass_scale=(0.9, 1.1),
                            servo_scale=(0.8, 1.2))
    key = jax.random.key(7)
    c_fn, c_params = make_world_evaluate_fn(timing, "mujoco", worlds=spec)
    w_fn, w_params = make_world_evaluate_fn(timing, "warp", worlds=spec)
    b = jax.jit(c_fn)(c_params, GENOMES[2:4], key)  # the medium and the fast gait
    a = jax.jit(w_fn)(w_params, GENOMES[2:4], key)
    assert a.velocity.shape == b.velocity.shape == (2, 2)
    vel_a, vel_b = np.asarray(a.velocity), np.asarray(b.velocity)
    assert np.all(np.abs(vel_a - vel_b) <= np.maximum(5.0, 0.06 * np.abs(vel_b))), (vel_a, vel_b)
    # each gait in each world is nearest that world's MuJoCo C value: worlds given to the wrong
    # gaits fail here (the medium gait's two worlds differ by 0.6 mm/s, Warp and C by < 0.01)
    for n in range(len(vel_b)):
        assert [int(np.argmin(np.abs(vel_b[n] - v))) for v in vel_a[n]] == [0, 1], (vel_a, vel_b)
    # the worlds differ from each other (the fields really are batched, not shared): the fast
    # gait by ~20 mm/s in both backends
    assert np.max(np.abs(vel_a[:, 0] - vel_a[:, 1])) > 5.0, vel_a
    assert np.max(np.abs(vel_b[:, 0] - vel_b[:, 1])) > 5.0, vel_b
