"""Hinge-angle decomposition (retarget.hinges): exact where the hinges can make the rotation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget import hinges as H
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


def _gauss_newton_every_frame(axes, target, lo, hi, direction, weight=H.DIRECTION_WEIGHT):
    """The fit as defined: every frame in every iteration until all steps are below 1e-12 rad."""
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    theta = H.initial_angles(axes, target, lo, hi)
    k = axes.shape[0]
    current, res = H._residual(axes, theta, target, direction, weight)
    cost = np.einsum("fr,fr->f", res, res)
    damping = np.full(theta.shape[0], H.GN_DAMPING)
    for _ in range(H.GN_ITERATIONS):
        prefix = np.broadcast_to(np.eye(3), current.shape).copy()
        spatial = np.empty((theta.shape[0], 3, k))
        for i, axis in enumerate(axes):
            spatial[:, :, i] = prefix @ axis
            prefix = prefix @ H.axis_rotations(axis, theta[:, i])
        jac = spatial
        if direction is not None:
            turned = np.cross(np.swapaxes(spatial, 1, 2), (current @ direction)[:, None, :])
            jac = np.concatenate([spatial, weight * np.swapaxes(turned, 1, 2)], axis=1)
        jtj = np.swapaxes(jac, 1, 2) @ jac + damping[:, None, None] * np.eye(k)
        step = -np.linalg.solve(jtj, np.einsum("fri,fr->fi", jac, res)[..., None])[..., 0]
        step = np.clip(step, -H.MAX_STEP_RAD, H.MAX_STEP_RAD)
        trial = theta + step
        trial_current, trial_res = H._residual(axes, trial, target, direction, weight)
        trial_cost = np.einsum("fr,fr->f", trial_res, trial_res)
        better = trial_cost < cost
        theta = np.where(better[:, None], trial, theta)
        current = np.where(better[:, None, None], trial_current, current)
        res = np.where(better[:, None], trial_res, res)
        cost = np.where(better, trial_cost, cost)
        damping = np.where(better, np.maximum(damping / 3.0, H.GN_DAMPING), damping * 4.0 + 1e-6)
        if np.max(np.abs(step), initial=0.0) < 1e-12:
            break
    return H.wrap_into_range(theta, lo, hi)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_the_fit_gives_the_every_frame_iteration_to_the_last_bit(k, seed):
    # Frames that have stopped leave the iteration early; what each frame ends with must not
    # change (rotations near what the hinges can make and far from it: many frames stall for
    # many iterations, some converge slowly).
    rng = np.random.default_rng(10 * k + seed)
    axes = np.eye(3)[rng.permutation(3)[:k]] if seed % 2 else rng.normal(size=(k, 3))
    frames = int(rng.integers(200, 800))
    unit = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    noise = Rotation.from_rotvec(rng.normal(0.0, [0.02, 0.3][seed // 2], (frames, 3))).as_matrix()
    target = compose(unit, rng.uniform(-2.0, 2.0, (frames, k))) @ noise
    lo, hi = np.full(k, -2.5), np.full(k, 2.5)
    for direction in (None, np.array([0.0, 0.0, -1.0])):
        np.testing.assert_array_equal(
            solve_hinge_angles(axes, target, lo, hi, direction),
            _gauss_newton_every_frame(axes, target, lo, hi, direction),
        )


def test_targets_slightly_off_a_rotation_take_scipys_orthogonalised_path_as_before():
    # Sheared by 1e-9 (a target built from rounded data): scipy orthogonalises such matrices
    # (columns 1e-9 from perpendicular); the fit must not skip that (its figures equal the
    # every-frame fit's, whose scipy calls test every matrix).
    axes = np.eye(3)[[1, 0, 2]]
    shear = np.eye(3)
    shear[0, 1] = 1e-9
    target = Rotation.random(300, random_state=5).as_matrix() @ shear
    lo, hi = np.full(3, -2.5), np.full(3, 2.5)
    for k, direction in ((1, np.array([0.0, 0.0, -1.0])), (3, None)):
        np.testing.assert_array_equal(
            solve_hinge_angles(axes[:k], target, lo[:k], hi[:k], direction),
            _gauss_newton_every_frame(axes[:k], target, lo[:k], hi[:k], direction),
        )
