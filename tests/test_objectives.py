"""Objectives on hand-made samples: stability margin geometry, velocity, vibration, falls."""

import jax.numpy as jnp
import numpy as np
import pytest

from mjx_gait import model, objectives
from mjx_gait.objectives import stability_margin

SQUARE = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])  # LF RF LH RH order


def test_square_centre_and_offsets():
    assert float(stability_margin(SQUARE, np.zeros(2))) == pytest.approx(1.0)
    assert float(stability_margin(SQUARE, np.array([0.5, 0.2]))) == pytest.approx(0.5)
    assert float(stability_margin(SQUARE, np.array([1.0, 0.0]))) == pytest.approx(0.0, abs=1e-6)


def test_any_paw_order_gives_the_same_hull():
    crossed = SQUARE[[0, 3, 1, 2]]  # the "polygon" in this order self-intersects
    for p in ([0.0, 0.0], [0.3, -0.6], [2.0, 0.5]):
        assert float(stability_margin(crossed, np.array(p))) == pytest.approx(
            float(stability_margin(SQUARE, np.array(p))), abs=1e-6)


def test_paw_inside_triangle_of_the_other_three():
    feet = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [1.0, 1.0]])  # 4th paw inside
    # hull is the triangle; point (0.5, 2) is 0.5 from the edge x = 0, far from the others
    assert float(stability_margin(feet, np.array([0.5, 2.0]))) == pytest.approx(0.5)
    # 0.1 from the inner paw, 1.0 from the edge y = 0: the inner paw's segments are no hull edges
    assert float(stability_margin(feet, np.array([1.1, 1.0]))) == pytest.approx(1.0)


def test_com_outside_is_negative_distance():
    assert float(stability_margin(SQUARE, np.array([3.0, 0.0]))) == pytest.approx(-2.0)
    corner = float(stability_margin(SQUARE, np.array([2.0, 2.0])))
    assert corner == pytest.approx(-np.sqrt(2.0))


def test_batched_shapes():
    feet = np.broadcast_to(SQUARE, (5, 3, 4, 2))
    com = np.zeros((5, 3, 2))
    assert stability_margin(feet, com).shape == (5, 3)


def _samples(k=401, period=0.03, speed_mm_s=50.0, heading_deg=0.0, height=0.146):
    t = np.arange(k) * period
    h = np.radians(heading_deg)
    fwd = np.array([np.cos(h), np.sin(h)])
    com = np.zeros((k, 3))
    com[:, :2] = (speed_mm_s / 1e3) * t[:, None] * fwd
    com[:, 2] = 0.12
    paws = np.zeros((k, 4, 3))
    paws[:, :, :2] = com[:, None, :2] + 0.06 * SQUARE
    quat = np.tile([np.cos(h / 2), 0, 0, np.sin(h / 2)], (k, 1))
    acc = np.tile([0.0, 0.0, 9.81], (k, 1))
    acc[::2, 0] += 0.981  # +-0.05 g square wave on x: std 0.05 g
    torso = np.zeros((k, 3))
    torso[:, 2] = height
    return {
        "accelerometer": jnp.asarray(acc), "com": jnp.asarray(com),
        "torso_pos": jnp.asarray(torso), "torso_quat": jnp.asarray(quat),
        "paw_pos": jnp.asarray(paws), "touch": jnp.ones((k, 4)),
    }


@pytest.mark.parametrize("heading", [0.0, 30.0, -120.0])
def test_velocity_along_initial_heading(heading):
    o = objectives.compute(_samples(speed_mm_s=50.0, heading_deg=heading), 0.03)
    assert float(o.velocity) == pytest.approx(50.0, rel=1e-3)
    assert abs(float(o.lateral_mm)) < 1e-3
    assert float(o.wsm) == pytest.approx(60.0, rel=1e-3)  # 0.06 m half-width square, in mm
    assert float(o.vibration) == pytest.approx(0.05, rel=1e-2)
    assert not bool(o.fallen)
    assert float(o.stance_slip) == pytest.approx(50.0, rel=1e-2)  # paws carried along: slip


def test_fallen_when_low_or_tilted():
    assert bool(objectives.compute(_samples(height=0.05), 0.03).fallen)
    s = _samples()
    tilt = np.radians(60.0)
    s["torso_quat"] = s["torso_quat"].at[200:].set(
        jnp.array([np.cos(tilt / 2), np.sin(tilt / 2), 0, 0]))
    o = objectives.compute(s, 0.03)
    assert bool(o.fallen) and float(o.max_tilt_deg) == pytest.approx(60.0, abs=0.01)


def test_field_shapes_match_model():
    assert set(model.FIELD_SHAPES) == set(_samples())
