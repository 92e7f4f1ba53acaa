"""Hinge-angle decomposition (retarget.hinges): exact where the hinges can make the rotation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.hinges import compose, is_rotation_stack, solve_hinge_angles

LIMIT = np.radians(150.0)


@pytest.mark.parametrize("axes", [[[0, 1, 0]], [[1, 0, 0], [0, 0, 1]], [[0, 1, 0], [1, 0, 0], [0, 0, 1]]])
@pytest.mark.parametrize("with_direction", [False, True])
def test_rotations_the_hinges_can_make_give_back_their_angles(axes, with_direction):
    axes = np.array(axes, float)
    rng = np.random.default_rng(len(axes))
    theta = rng.uniform(-1.2, 1.2, (400, len(axes)))  # inside the ranges, away from gimbal lock
    target = compose(axes, theta)
    lo, hi = np.full(len(axes), -LIMIT), np.full(len(axes), LIMIT)
    got = solve_hinge_angles(axes, target, lo, hi, np.array([0.0, 0.0, -1.0]) if with_direction else None)
    np.testing.assert_allclose(got, theta, atol=1e-9)


def test_a_knee_asked_to_twist_points_the_shin_where_the_target_points_it():
    # One hinge about y cannot twist about the bone (z): the rotation error is traded for the
    # bone direction, so the shin's direction is met closer than by ignoring it.
    rng = np.random.default_rng(3)
    bend = rng.uniform(0.2, 1.5, 300)
    twist = rng.uniform(-0.4, 0.4, 300)
    target = (
        Rotation.from_rotvec(np.c_[np.zeros(300), bend, np.zeros(300)]).as_matrix()
        @ Rotation.from_rotvec(np.c_[np.zeros(300), np.zeros(300), twist]).as_matrix()
    )
    axes = np.array([[0.0, 1.0, 0.0]])
    bone = np.array([0.0, 0.0, -1.0])
    lo, hi = np.array([-LIMIT]), np.array([LIMIT])
    pointed = solve_hinge_angles(axes, target, lo, hi, bone)
    plain = solve_hinge_angles(axes, target, lo, hi, None)
    wanted = target @ bone
    miss_pointed = np.linalg.norm(compose(axes, pointed) @ bone - wanted, axis=1)
    miss_plain = np.linalg.norm(compose(axes, plain) @ bone - wanted, axis=1)
    assert np.all(miss_pointed <= miss_plain + 1e-12)
    np.testing.assert_allclose(pointed[:, 0], bend, atol=1e-6)  # a twist about the bone leaves its direction


def test_is_rotation_stack_tells_rotations_from_near_misses_and_reflections():
    rotations = Rotation.random(50, random_state=0).as_matrix()
    assert is_rotation_stack(rotations)
    scaled = rotations.copy()
    scaled[7] *= 1.0 + 1e-11
    assert not is_rotation_stack(scaled)
    mirrored = rotations.copy()
    mirrored[3, :, 0] *= -1.0
    assert not is_rotation_stack(mirrored)
