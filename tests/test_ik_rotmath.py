"""Robust rotation primitives of the CCD kernels (paper 15: no NaN from acos/zero crosses)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.ik.rotmath import (
    axis_angle_matrix,
    corrective_rotation,
    matrix_to_quat,
    matrix_to_rotvec,
    quat_to_matrix,
    rotvec_to_quat,
)


def test_corrective_rotation_turns_u_onto_v():
    rng = np.random.default_rng(0)
    for _ in range(50):
        u, v = rng.normal(size=3), rng.normal(size=3)
        out = np.zeros(3)
        assert corrective_rotation(u, v, out)
        rotated = Rotation.from_rotvec(out).apply(u)
        np.testing.assert_allclose(rotated / np.linalg.norm(rotated), v / np.linalg.norm(v), atol=1e-12)


@pytest.mark.parametrize(
    "u,v,angle",
    [
        ((1, 0, 0), (1, 0, 0), 0.0),  # parallel: zero cross product, not normalised
        ((1, 0, 0), (1, 1e-17, 0), 0.0),  # near-parallel: dot slightly above 1 after rounding
        ((1, 0, 0), (-1, 0, 0), np.pi),  # opposite: pi about a perpendicular axis
        ((0, 0, 2), (0, 0, -3), np.pi),
    ],
)
def test_corrective_rotation_degenerate_pairs_are_finite(u, v, angle):
    out = np.zeros(3)
    corrective_rotation(np.array(u, float), np.array(v, float), out)
    assert np.all(np.isfinite(out))
    assert np.linalg.norm(out) == pytest.approx(angle, abs=1e-12)
    if angle:
        assert abs(np.dot(out, u)) < 1e-12  # the axis is perpendicular to u


def test_corrective_rotation_zero_length_gives_no_rotation():
    out = np.ones(3)
    assert not corrective_rotation(np.zeros(3), np.array([1.0, 0, 0]), out)
    assert np.all(out == 0.0)


def test_matrix_quat_round_trip_and_axis_angle():
    rng = np.random.default_rng(1)
    for r in Rotation.random(30, random_state=2):
        m = r.as_matrix()
        q = np.zeros(4)
        matrix_to_quat(m, q)
        back = np.zeros((3, 3))
        quat_to_matrix(q, back)
        np.testing.assert_allclose(back, m, atol=1e-12)
        assert q[0] >= 0
        rv = np.zeros(3)
        matrix_to_rotvec(m, rv)
        np.testing.assert_allclose(Rotation.from_rotvec(rv).as_matrix(), m, atol=1e-9)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    out = np.zeros((3, 3))
    axis_angle_matrix(axis, 0.7, out)
    np.testing.assert_allclose(out, Rotation.from_rotvec(0.7 * axis).as_matrix(), atol=1e-12)
    q = np.zeros(4)
    rotvec_to_quat(0.7 * axis, q)
    np.testing.assert_allclose(q, Rotation.from_rotvec(0.7 * axis).as_quat(scalar_first=True), atol=1e-12)
