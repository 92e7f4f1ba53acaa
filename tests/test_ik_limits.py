"""Hinge clamping on the circle and swing-twist limits for ball joints (paper 7, 14, App. A)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.ik.limits import best_hinge_step, clamp_ball, swing_twist, wrap_angle
from retarget.ik.rotmath import quat_angle, quat_mul


def test_wrap_angle_range():
    for a in np.linspace(-20, 20, 101):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


def test_best_hinge_step_inside_outside_and_alias():
    assert best_hinge_step(0.3, -1.0, 1.0) == pytest.approx(0.3)
    assert best_hinge_step(1.5, -1.0, 1.0) == pytest.approx(1.0)  # clamp to the nearer end
    # 3.0 rad is outside; around the circle -1.0 is closer to it than +1.0 is? cos(-1-3) vs cos(1-3)
    assert best_hinge_step(3.0, -1.0, 1.0) == pytest.approx(1.0)
    # An alias 2*pi away that lies inside the range is used: target -3 rad == +3.28 rad.
    assert best_hinge_step(-3.0, -0.5, 4.0) == pytest.approx(-3.0 + 2 * math.pi)


def test_swing_twist_recomposes_and_twist_is_about_axis():
    axis = np.array([0.0, 0.0, 1.0])
    for r in Rotation.random(40, random_state=3):
        q = r.as_quat(scalar_first=True)
        swing, twist = np.zeros(4), np.zeros(4)
        swing_twist(q, axis, swing, twist)
        back = np.zeros(4)
        quat_mul(swing, twist, back)
        assert np.allclose(back, q, atol=1e-12) or np.allclose(back, -q, atol=1e-12)
        assert abs(twist[1]) < 1e-12 and abs(twist[2]) < 1e-12  # Eq. (14): twist = (w, 0, 0, z)
        assert abs(swing[3]) < 1e-12  # Eq. (15): swing has no z part
        # The swing moves the twist axis exactly as q does.
        np.testing.assert_allclose(Rotation.from_quat(swing, scalar_first=True).apply(axis), r.apply(axis), atol=1e-10)


def test_clamp_ball_respects_swing_twist_and_total_limits():
    axis = np.array([0.0, 1.0, 0.0])
    swing_max, twist_max, total = 0.6, 0.3, 0.7
    for r in Rotation.random(60, random_state=4):
        q = r.as_quat(scalar_first=True)
        clamp_ball(q, axis, swing_max, twist_max, total)
        assert abs(np.linalg.norm(q) - 1) < 1e-12
        swing, twist = np.zeros(4), np.zeros(4)
        swing_twist(q, axis, swing, twist)
        assert quat_angle(swing) <= swing_max + 1e-9
        assert quat_angle(twist) <= twist_max + 1e-9
        assert quat_angle(q) <= total + 1e-9


def test_clamp_ball_keeps_rotation_inside_limits_unchanged():
    q = Rotation.from_rotvec([0.1, 0.05, 0.0]).as_quat(scalar_first=True)
    before = q.copy()
    clamp_ball(q, np.array([0.0, 0.0, 1.0]), 1.0, 1.0, 1.0)
    np.testing.assert_allclose(q, before, atol=1e-12)
