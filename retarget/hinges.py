"""Decomposing rotations into the angles of a body's hinge joints, batched over frames.

MuJoCo composes a body's hinges in order, each about its axis in the body frame:
``R(theta) = R(a_1, theta_1) @ R(a_2, theta_2) @ ... @ R(a_k, theta_k)``. Given target
rotations L (F, 3, 3) this finds theta (F, k):

- 3 mutually orthogonal axes: exact Euler decomposition in the basis of the axes (scipy), both
  branches tried and the one inside (or nearest to) the joint ranges kept;
- 1 axis: closed-form best rotation about it; 2 axes: the first angle brings the second axis
  where L puts it, the second takes the best rotation about it;
- anything else (non-orthogonal triplets, more hinges): zeros as the initial guess;

then a few damped Gauss-Newton iterations on the residual [rotation error; weighted error of a
bone direction], which leave an exact solution untouched and, when the hinges cannot produce L,
trade the remaining rotation error for pointing the bone (knee, elbow) where L points it.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

#: Axes whose pairwise |cos| is below this count as orthogonal (exact Euler decomposition).
ORTHO_TOL = 1e-9
#: Weight of the bone-direction residual relative to the rotation residual [1/rad].
DIRECTION_WEIGHT = 3.0
GN_ITERATIONS = 25
GN_DAMPING = 1e-9
MAX_STEP_RAD = 0.5
#: Below this |angle| [rad] half a unit in the last place is < 1e-12 (the loop's end test).
SETTLED_MAX_RAD = 1000.0


def axis_rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations by angle (F,) [rad] about the unit axis (3,) (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s = np.sin(angle)[:, None, None]
    c = np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def compose(axes: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """(F, 3, 3) product of the hinge rotations for theta (F, k)."""
    out = np.broadcast_to(np.eye(3), (theta.shape[0], 3, 3)).copy()
    for i, axis in enumerate(axes):
        out = out @ axis_rotations(axis, theta[:, i])
    return out


def best_single_angle(axis: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(F,) angle about `axis` whose rotation is closest (Frobenius) to target (F, 3, 3)."""
    skew = target - np.swapaxes(target, 1, 2)
    w = 0.5 * np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
    trace = np.trace(target, axis1=1, axis2=2)
    along = np.einsum("i,fij,j->f", axis, target, axis)
    return np.arctan2(2.0 * w @ axis, trace - along)


def _angle_bringing(axis: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """(F,) angle about `axis` turning the unit vector src (3,) towards dst (F, 3)."""
    src_p = src - axis * (axis @ src)
    dst_p = dst - np.outer(dst @ axis, axis)
    return np.arctan2(np.cross(src_p, dst_p) @ axis, dst_p @ src_p)


def _range_violation(theta: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return (np.maximum(lo - theta, 0.0) + np.maximum(theta - hi, 0.0)).sum(axis=1)


def wrap_into_range(theta: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Add multiples of 2 pi so each angle lies nearest the middle of its range."""
    mid = 0.5 * (lo + hi)
    return theta - 2.0 * np.pi * np.round((theta - mid) / (2.0 * np.pi))


def _euler_init(axes: np.ndarray, target: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    basis = axes.T.copy()
    sign = np.ones(3)
    if np.linalg.det(basis) < 0:
        basis[:, 2] *= -1.0
        sign[2] = -1.0
    local = np.einsum("ji,fjk,kl->fil", basis, target, basis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gimbal lock: scipy still returns a valid decomposition
        first = Rotation.from_matrix(local, assume_valid=is_rotation_stack(local)).as_euler("XYZ") * sign
    # The other Tait-Bryan branch (a + pi, pi - b, c + pi); a flipped third axis keeps its form.
    second = np.stack([first[:, 0] + np.pi, np.pi - first[:, 1], first[:, 2] + np.pi], axis=1)
    first = wrap_into_range(first, lo, hi)
    second = wrap_into_range(second, lo, hi)
    pick = _range_violation(second, lo, hi) < _range_violation(first, lo, hi) - 1e-12
    return np.where(pick[:, None], second, first)


def initial_angles(axes: np.ndarray, target: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    k = axes.shape[0]
    frames = target.shape[0]
    if k == 1:
        return best_single_angle(axes[0], target)[:, None]
    if k == 2:
        first = _angle_bringing(axes[0], axes[1], target @ axes[1])
        rest = np.swapaxes(axis_rotations(axes[0], first), 1, 2) @ target
        return np.stack([first, best_single_angle(axes[1], rest)], axis=1)
    gram = np.abs(axes @ axes.T - np.eye(k))
    if k == 3 and gram.max() < ORTHO_TOL:
        return _euler_init(axes, target, lo, hi)
    return np.zeros((frames, k))


#: Targets this close to orthonormal (|M M^T - I| per entry) keep their products with hinge
#: rotations within scipy's own 1e-12 test, so `from_matrix` may skip the test (same result).
ORTHONORMAL_TOL = 1e-13


def is_rotation_stack(matrices: np.ndarray, tol: float = ORTHONORMAL_TOL) -> bool:
    """Every matrix of (F, 3, 3) is orthonormal within `tol` per entry, with determinant > 0."""
    gram = matrices @ np.swapaxes(matrices, 1, 2)
    det = np.einsum("fi,fi->f", np.cross(matrices[:, 0], matrices[:, 1]), matrices[:, 2])
    return bool(np.all(np.abs(gram - np.eye(3)) <= tol) and np.all(det > 0))


def _residual(axes, theta, target, direction, weight, valid_target=False):
    """(current rotations, residual) at theta. valid_target: `target` passed `is_rotation_stack`,
    so scipy's orthogonality test of current @ target^T (which it would pass) is skipped."""
    current = compose(axes, theta)
    rot_err = Rotation.from_matrix(current @ np.swapaxes(target, 1, 2), assume_valid=valid_target).as_rotvec()
    if direction is None:
        return current, rot_err
    dir_err = weight * (current @ direction - target @ direction)
    return current, np.concatenate([rot_err, dir_err], axis=1)


def solve_hinge_angles(
    axes: np.ndarray,
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    direction: np.ndarray | None = None,
    weight: float = DIRECTION_WEIGHT,
) -> np.ndarray:
    """Hinge angles (F, k) [rad] best reproducing target rotations (F, 3, 3), unclamped.

    axes: (k, 3) unit hinge axes in the body frame, in MuJoCo's composition order.
    lo, hi: (k,) angle ranges [rad] (relative to qpos0); used to choose between equivalent
        solutions and 2 pi wraps, not to clamp.
    direction: optional (3,) unit bone direction in the body frame whose image is weighted
        `weight` in the fit.
    """
    axes = np.asarray(axes, dtype=float)
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    theta = initial_angles(axes, target, lo, hi)
    k = axes.shape[0]
    valid = is_rotation_stack(target)
    current, res = _residual(axes, theta, target, direction, weight, valid)
    cost = np.einsum("fr,fr->f", res, res)
    damping = np.full(theta.shape[0], GN_DAMPING)
    # Frames still moving. A frame's iterations depend on it alone (the loop ends for all at
    # once); a single hinge whose rejected step left its angle unchanged is done: its state stays,
    # the damping only grows and the next steps shrink (none of them can reach 1e-12 rad).
    active = np.arange(theta.shape[0])
    for _ in range(GN_ITERATIONS):
        th, cur, rs = theta[active], current[active], res[active]
        prefix = np.broadcast_to(np.eye(3), cur.shape).copy()
        spatial = np.empty((th.shape[0], 3, k))
        for i, axis in enumerate(axes):
            spatial[:, :, i] = prefix @ axis
            prefix = prefix @ axis_rotations(axis, th[:, i])
        jac = spatial
        if direction is not None:
            pointed = cur @ direction
            turned = np.cross(np.swapaxes(spatial, 1, 2), pointed[:, None, :])  # (F, k, 3)
            jac = np.concatenate([spatial, weight * np.swapaxes(turned, 1, 2)], axis=1)
        jtj = np.swapaxes(jac, 1, 2) @ jac + damping[active, None, None] * np.eye(k)
        step = -np.linalg.solve(jtj, np.einsum("fri,fr->fi", jac, rs)[..., None])[..., 0]
        step = np.clip(step, -MAX_STEP_RAD, MAX_STEP_RAD)
        trial = th + step
        trial_current, trial_res = _residual(axes, trial, target[active], direction, weight, valid)
        trial_cost = np.einsum("fr,fr->f", trial_res, trial_res)
        better = trial_cost < cost[active]
        theta[active] = np.where(better[:, None], trial, th)
        current[active] = np.where(better[:, None, None], trial_current, cur)
        res[active] = np.where(better[:, None], trial_res, rs)
        cost[active] = np.where(better, trial_cost, cost[active])
        damping[active] = np.where(better, np.maximum(damping[active] / 3.0, GN_DAMPING), damping[active] * 4.0 + 1e-6)
        if np.max(np.abs(step), initial=0.0) < 1e-12:
            break
        if k == 1:
            done = ~better & (trial[:, 0] == th[:, 0]) & (np.abs(th[:, 0]) < SETTLED_MAX_RAD)
            active = active[~done]
    return wrap_into_range(theta, lo, hi)
