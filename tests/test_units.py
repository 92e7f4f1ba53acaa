"""Unit and up-axis detection rules (retarget.units) and the change of basis helpers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.conventions import R_ZUP_FROM_YUP
from retarget.errors import UnknownNameError
from retarget.skeleton import Motion, Skeleton
from retarget.units import (
    CMU_UNIT_M,
    basis_to_zup,
    body_joints,
    conjugate_quats,
    detect_unit,
    detect_up_axis,
    standing_height_m,
)


@pytest.mark.parametrize(
    "height, label, scale",
    [
        (1.75, "m", 1.0),
        (31.0, "cmu (0.056444 m)", CMU_UNIT_M),
        (72.0, "in", 0.0254),
        (175.0, "cm", 0.01),
        (1750.0, "mm", 0.001),
        (8.0, "cm (assumed)", 0.01),  # a toy chain: no unit makes it a person
        (500.0, "cm (assumed)", 0.01),
    ],
)
def test_detect_unit_by_standing_height(height, label, scale):
    unit = detect_unit(height)
    assert (unit.label, unit.scale_m) == (label, pytest.approx(scale))


def test_every_detected_unit_gives_a_human_height():
    from retarget.units import LENGTH_UNITS

    for unit in LENGTH_UNITS:
        for height in np.linspace(unit.min_height, unit.max_height, 7)[:-1]:
            assert detect_unit(height) == unit
            assert 0.5 <= height * unit.scale_m <= 3.0  # metres


def test_up_axis_prefers_y_unless_clearly_z():
    t_pose_y_up = np.array([[0, 0, 0], [0, 1.7, 0], [-0.8, 1.4, 0], [0.8, 1.4, 0]])
    assert detect_up_axis([t_pose_y_up]) == "Y"
    t_pose_z_up = t_pose_y_up[:, [0, 2, 1]]
    assert detect_up_axis([t_pose_z_up]) == "Z"
    # Arms spread along Y in a Z-up file: Y and Z extents close, so the BVH default wins.
    ambiguous = np.array([[0, 0, 0], [0, 0, 1.7], [0, -0.8, 1.4], [0, 0.8, 1.4]])
    assert detect_up_axis([ambiguous]) == "Y"


def test_body_joints_skip_reference_nodes_above_the_first_branch():
    parents = np.array([-1, 0, 1, 2, 1, 4])  # ref -> hips -> {spine, leg}
    skel = Skeleton(("ref", "hips", "spine", "head", "leg", "foot"), parents, np.zeros((6, 3)))
    assert body_joints(skel).tolist() == [1, 2, 3, 4, 5]
    line = Skeleton(("a", "b", "c"), np.array([-1, 0, 1]), np.zeros((3, 3)))
    assert body_joints(line).tolist() == [0, 1, 2]


def test_standing_height_ignores_a_far_reference_root():
    parents = np.array([-1, 0, 1, 1])
    offsets = np.array([[0, 0, 0], [5, 5, 0.9], [0, 0, 0.8], [0, 0, -0.9]])
    skel = Skeleton(("ref", "hips", "head", "foot"), parents, offsets)
    quats = np.tile([1.0, 0, 0, 0], (1, 4, 1))
    motion = Motion(skel, 30, np.zeros((1, 3)), quats)
    assert standing_height_m(motion) == pytest.approx(1.7, abs=1e-12)


def test_conjugate_quats_equals_basis_change_of_matrices():
    rng = np.random.default_rng(3)
    rot = Rotation.random(20, random_state=rng)
    quats = rot.as_quat(scalar_first=True)
    expected = R_ZUP_FROM_YUP @ rot.as_matrix() @ R_ZUP_FROM_YUP.T
    got = Rotation.from_quat(conjugate_quats(quats, R_ZUP_FROM_YUP), scalar_first=True).as_matrix()
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_basis_to_zup():
    np.testing.assert_array_equal(basis_to_zup("Y") @ [0, 1, 0], [0, 0, 1])
    np.testing.assert_array_equal(basis_to_zup("Z"), np.eye(3))
    with pytest.raises(UnknownNameError, match="valid: Y, Z"):
        basis_to_zup("X")
