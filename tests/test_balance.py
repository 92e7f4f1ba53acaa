"""Centre of mass and its margin inside the support polygon, on known poses."""

from __future__ import annotations

import numpy as np

from retarget.balance import BALANCE_MARGIN_M, balance_shift, centre_of_mass, support_margins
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
