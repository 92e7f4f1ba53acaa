"""Centre of mass and its margin inside the support polygon, on known poses."""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from retarget.balance import (
    BALANCE_MARGIN_M,
    ZMP_TOLERANCE_M,
    acceleration_operator,
    balance_shift,
    centre_of_mass,
    nearest_in_polygon,
    shrink_polygon,
    support_hulls,
    support_margins,
    zero_moment_point,
    zmp_correction,
)
from retarget.mjcf import compile_mjcf, forward_kinematics
from retarget.planting import plan_support
from retarget.resources import skeleton_path


def square_feet_plan(frames: int = 3):
    """Both feet planted at y = +-0.1 m, each footprint a 0.2 x 0.1 m rectangle."""
    contacts = np.ones((frames, 2), bool)
    pos = np.zeros((frames, 2, 3))
    pos[:, 0, 1], pos[:, 1, 1] = 0.1, -0.1
    quat = np.tile([1.0, 0, 0, 0], (frames, 2, 1))
    plan = plan_support(contacts, pos, quat, np.zeros(2), np.tile([1.0, 0, 0, 0], (2, 1)))
    outline = np.array([[x, y, 0.0] for x in (-0.1, 0.1) for y in (-0.05, 0.05)])
    return plan, [outline, outline]


def test_margin_is_the_signed_distance_to_the_polygon_edge():
    plan, outlines = square_feet_plan()
    com = np.array([[0.0, 0.0], [0.08, 0.0], [0.2, 0.0]])
    margin = support_margins(plan, outlines, com)
    np.testing.assert_allclose(margin, [0.1, 0.02, -0.1], atol=1e-12)  # polygon x in [-0.1, 0.1]


def test_shift_brings_a_short_margin_back_inside_by_the_wanted_margin():
    plan, outlines = square_feet_plan()
    com = np.array([[0.0, 0.0], [0.095, 0.0], [0.2, 0.0]])
    margin = support_margins(plan, outlines, com)
    shift = balance_shift(plan, outlines, com, margin)
    np.testing.assert_allclose(shift[0], 0.0)
    after = support_margins(plan, outlines, com + shift)
    assert np.all(after[1:] >= BALANCE_MARGIN_M - 1e-9)


def test_rest_pose_centre_of_mass_is_between_the_feet_at_hip_height():
    tree = compile_mjcf(skeleton_path())
    xpos, xquat = forward_kinematics(tree, tree.qpos0[None])
    com = centre_of_mass(tree, xpos, xquat)[0]
    feet = xpos[0, [tree.body("left_foot"), tree.body("right_foot")]]
    assert abs(com[1] - feet[:, 1].mean()) < 0.01  # symmetric model [m]
    assert 0.85 < com[2] < 1.1  # an adult's centre of mass is near the hips [m]


def test_zero_moment_point_of_a_swinging_centre_of_mass_is_the_cart_table_formula():
    # c_x(t) = A sin(w t) at constant height h: c_x'' = -w^2 c_x, so p_x = c_x (1 + h w^2 / g).
    # With A = 0.05 m, w = 2 pi 0.5 rad/s, h = 0.9 m: 1 + 0.9 * 9.8696 / 9.81 = 1.9055.
    fps, frames = 100.0, 301
    t = np.arange(frames) / fps
    com = np.stack([0.05 * np.sin(np.pi * t), np.full(frames, 0.02), np.full(frames, 0.9)], axis=1)
    zmp = zero_moment_point(com, fps)
    inner = slice(20, -20)  # the cubic fit of the clip's ends is not the interior's kernel
    np.testing.assert_allclose(zmp[inner, 0], 1.9055 * com[inner, 0], atol=2e-4)  # [m]
    np.testing.assert_allclose(zmp[:, 1], 0.02, atol=1e-12)  # no sideways motion


def test_acceleration_operator_is_the_savitzky_golay_filter_with_its_edges():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(120, 2))
    operator = acceleration_operator(120, 60.0)  # 0.15 s at 60 fps: a 9-sample window
    expected = savgol_filter(x, 9, 3, deriv=2, delta=1 / 60.0, axis=0, mode="interp")
    np.testing.assert_allclose(operator @ x, expected, atol=1e-9)


def test_correction_brings_an_outside_zero_moment_point_inside_with_the_margin():
    # Both feet planted (polygon x in [-0.1, 0.1], y in [-0.15, 0.15]); the centre of mass
    # sways 0.15 m forward and back once a second at 0.9 m: its ZMP reaches
    # 0.15 * (1 + 0.9 * (2 pi)^2 / 9.81) = 0.69 m, far past the toes.
    fps, frames = 50.0, 200
    t = np.arange(frames) / fps
    com = np.stack([0.15 * np.sin(2 * np.pi * t), np.zeros(frames), np.full(frames, 0.9)], axis=1)
    plan, outlines = square_feet_plan(frames)
    index, polygons = support_hulls(plan, outlines)
    assert set(index) == {0}
    before = support_margins(plan, outlines, zero_moment_point(com, fps))
    assert before.min() < -0.5
    shift = zmp_correction(com, fps, index, polygons)
    moved = com.copy()
    moved[:, :2] += shift
    after = support_margins(plan, outlines, zero_moment_point(moved, fps))
    # inside by the margin, within the penalty's tolerance (a miss of ZMP_TOLERANCE_M costs as
    # much as a shift of ZMP_SHIFT_SCALE_M)
    assert after.min() >= BALANCE_MARGIN_M - ZMP_TOLERANCE_M
    # Its size: a shift in phase with the sway, amplitude a, moves the ZMP by
    # a (1 + 0.9 (2 pi)^2 / 9.81) = 4.62 a, so the 0.61 m to the shrunk edge (x = 0.08 m) needs
    # a = 0.13 m; the penalties on size and speed spread it, within 1.5x of that.
    assert 0.1 < np.abs(shift).max() < 0.2


def test_shrunk_polygon_edges_move_inward_by_the_margin():
    square = np.array([[-0.1, -0.15], [0.1, -0.15], [0.1, 0.15], [-0.1, 0.15]])
    shrunk = shrink_polygon(square, 0.02)
    np.testing.assert_allclose(np.sort(shrunk[:, 0]), [-0.08, -0.08, 0.08, 0.08], atol=1e-12)
    np.testing.assert_allclose(np.sort(shrunk[:, 1]), [-0.13, -0.13, 0.13, 0.13], atol=1e-12)
    np.testing.assert_allclose(shrink_polygon(square, 0.12), square)  # too thin for 12 cm: kept
    near = nearest_in_polygon(np.array([[0.3, 0.0], [0.0, 0.0], [0.3, 0.3]]), square)
    np.testing.assert_allclose(near, [[0.1, 0.0], [0.0, 0.0], [0.1, 0.15]], atol=1e-12)
