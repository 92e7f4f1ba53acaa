"""Forward kinematics of BVH clips against another library's ground truth and basic identities."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from retarget.conventions import R_ZUP_FROM_YUP, matrix_to_quat, quat_angle, quat_to_matrix
from retarget.io.bvh import load_bvh
from retarget.kinematics import forward_kinematics, forward_kinematics_matrices, joint_positions
from retarget.skeleton import Motion, Skeleton

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def walk01():
    # A copy of ../shared/mocap/ground_truth/walk01_fk (MIT), so this runs in a fresh clone too.
    folder = DATA / "walk01_fk"
    clip = load_bvh(folder / "walk01.bvh", scale=0.01, up="Y")
    header = (folder / "walk01_pos.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(folder / "walk01_pos.csv", delimiter=",", skiprows=1)
    return clip, header, table


def test_fk_matches_bvh_toolbox_ground_truth_on_every_joint_and_end_site(walk01):
    clip, header, table = walk01
    assert table.shape[0] == clip.motion.num_frames == 101
    points = [h[: -len(".x")] for h in header[1::3]]
    assert header[1::3] == [p + ".x" for p in points] and header[3::3] == [p + ".z" for p in points]
    # bvh-toolbox names End Sites "<parent>_End"; this package says "<parent>_end".
    names = [p[: -len("_End")] + "_end" if p.endswith("_End") else p for p in points]
    assert sorted(names) == sorted(clip.skeleton.names)  # 19 joints + 5 End Sites, nothing missed
    expected_cm_yup = table[:, 1:].reshape(101, len(points), 3)
    expected_m_zup = 0.01 * expected_cm_yup @ R_ZUP_FROM_YUP.T
    positions, _ = forward_kinematics(clip.motion)
    got = positions[:, [clip.skeleton.index(n) for n in names]]
    np.testing.assert_allclose(got, expected_m_zup, atol=1e-5, rtol=0)


def test_frame_times_match_the_ground_truth_time_column(walk01):
    clip, _, table = walk01
    np.testing.assert_allclose(np.arange(101) / clip.motion.fps, table[:, 0], atol=1e-4)


def _random_motion(rng: np.random.Generator, frames: int = 5) -> Motion:
    parents = np.array([-1, 0, 1, 2, 1, 4])
    skeleton = Skeleton(tuple("abcdef"), parents, rng.normal(size=(6, 3)))
    quats = rng.normal(size=(frames, 6, 4))
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    return Motion(skeleton, 30.0, rng.normal(size=(frames, 3)), quats)


def test_fk_composes_parent_rotation_then_offset():
    motion = _random_motion(np.random.default_rng(7))
    positions, rotations = forward_kinematics_matrices(motion)
    local = quat_to_matrix(motion.local_rotations)
    for j, parent in enumerate(motion.skeleton.parents):
        if parent < 0:
            np.testing.assert_allclose(positions[:, j], motion.root_translation, atol=1e-12)
            continue
        np.testing.assert_allclose(rotations[:, j], rotations[:, parent] @ local[:, j], atol=1e-12)
        expected = positions[:, parent] + np.einsum("fab,b->fa", rotations[:, parent], motion.skeleton.offsets[j])
        np.testing.assert_allclose(positions[:, j], expected, atol=1e-12)


def test_fk_keeps_bone_lengths_and_quaternion_output_matches_matrices():
    motion = _random_motion(np.random.default_rng(8))
    positions, quats = forward_kinematics(motion)
    _, matrices = forward_kinematics_matrices(motion)
    parents = motion.skeleton.parents
    lengths = np.linalg.norm(positions[:, 1:] - positions[:, parents[1:]], axis=-1)
    bone_lengths = np.linalg.norm(motion.skeleton.offsets[1:], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(bone_lengths, lengths.shape), atol=1e-12)
    assert np.max(quat_angle(quats, matrix_to_quat(matrices))) < 1e-9


def test_local_translations_replace_offsets():
    rng = np.random.default_rng(9)
    base = _random_motion(rng, frames=3)
    moved = rng.normal(size=(3, 6, 3))
    motion = Motion(base.skeleton, base.fps, base.root_translation, base.local_rotations, moved)
    positions, rotations = forward_kinematics_matrices(motion)
    np.testing.assert_allclose(
        positions[:, 2], positions[:, 1] + np.einsum("fab,fb->fa", rotations[:, 1], moved[:, 2]), atol=1e-12
    )


def test_quat_angle_of_one_rotation_and_between_two():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    rot = Rotation.random(200, random_state=rng)
    quat = rot.as_quat(scalar_first=True) * rng.uniform(0.5, 2.0, (200, 1))  # any length
    np.testing.assert_allclose(quat_angle(quat), rot.magnitude(), atol=1e-7)
    other = Rotation.random(200, random_state=rng)
    np.testing.assert_allclose(
        quat_angle(quat, other.as_quat(scalar_first=True)), (other.inv() * rot).magnitude(), atol=1e-7
    )
    assert quat_angle(np.array([0.0, 0.0, 1.0, 0.0])) == pytest.approx(np.pi)  # a half turn
    assert quat_angle(np.zeros(4)) == pytest.approx(np.pi)  # degenerate, but never NaN


def test_joint_positions_of_a_few_joints_equal_the_full_fk_bit_for_bit(walk01):
    clip = walk01[0]
    full, _ = forward_kinematics_matrices(clip.motion)
    last = clip.skeleton.num_joints - 1
    for joints in ([last], [3, 1, last], list(range(clip.skeleton.num_joints))):
        np.testing.assert_array_equal(joint_positions(clip.motion, joints), full[:, joints])
