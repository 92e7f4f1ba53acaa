"""Skeleton and Motion reject bad input with InvariantError; properties on random valid input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from retarget.errors import InvariantError, UnknownNameError
from retarget.skeleton import Motion, Skeleton


def chain(n: int = 3) -> Skeleton:
    return Skeleton(tuple(f"j{i}" for i in range(n)), np.arange(-1, n - 1), np.ones((n, 3)))


def identity(frames: int, joints: int) -> np.ndarray:
    quats = np.zeros((frames, joints, 4))
    quats[..., 0] = 1.0
    return quats


@st.composite
def trees(draw) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(1, 12))
    parents = np.array([-1] + [draw(st.integers(0, j - 1)) for j in range(1, n)], dtype=int)
    seed = draw(st.integers(0, 2**32 - 1))
    return parents, np.random.default_rng(seed).normal(size=(n, 3))


@settings(max_examples=50, deadline=None)
@given(trees())
def test_valid_trees_are_accepted_frozen_and_navigable(tree):
    parents, offsets = tree
    skel = Skeleton(tuple(f"n{i}" for i in range(len(parents))), parents, offsets)
    assert skel.num_joints == len(parents) and not skel.end_site.any()
    with pytest.raises(ValueError):
        skel.offsets[0, 0] = 1.0  # read-only arrays
    for j in range(skel.num_joints):
        assert skel.chain_to_root(j)[-1] == 0 and skel.index(f"n{j}") == j
        assert all(skel.parents[c] == j for c in skel.children(j))


@settings(max_examples=50, deadline=None)
@given(trees(), st.integers(0, 11))
def test_duplicate_names_are_rejected(tree, dup):
    parents, offsets = tree
    n = len(parents)
    assume(n >= 2)
    names = [f"n{i}" for i in range(n)]
    names[dup % (n - 1) + 1] = names[0]
    with pytest.raises(InvariantError, match="unique names"):
        Skeleton(tuple(names), parents, offsets)


@pytest.mark.parametrize(
    "parents, match",
    [([0, 0, 1], "one root"), ([-1, -1, 1], "one root"), ([-1, 2, 0], r"parents\[j\] < j"), ([-1, 0], "shape")],
)
def test_bad_parents_are_rejected(parents, match):
    with pytest.raises(InvariantError, match=match):
        Skeleton(("a", "b", "c"), np.array(parents), np.zeros((3, 3)))


def test_bad_offsets_and_empty_skeletons_are_rejected():
    with pytest.raises(InvariantError, match=r"shape \(3, 3\)"):
        Skeleton(("a", "b", "c"), np.array([-1, 0, 1]), np.zeros((3, 2)))
    with pytest.raises(InvariantError, match="finite"):
        Skeleton(("a", "b", "c"), np.array([-1, 0, 1]), np.array([[0, 0, 0], [np.nan, 0, 0], [0, 0, 0]]))
    with pytest.raises(InvariantError, match="at least one joint"):
        Skeleton((), np.array([], int), np.zeros((0, 3)))


def test_unknown_joint_name_lists_valid_names():
    with pytest.raises(UnknownNameError, match="valid: j0, j1, j2"):
        chain().index("hip")


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_random_unit_quaternions_are_accepted_and_renormalised(frames, seed):
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(frames, 3, 4))
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    quats *= 1 + 1e-7  # within the 1e-6 tolerance: accepted, then renormalised
    motion = Motion(chain(), 30, rng.normal(size=(frames, 3)), quats)
    np.testing.assert_allclose(np.linalg.norm(motion.local_rotations, axis=-1), 1.0, atol=1e-15)
    assert motion.num_frames == frames and motion.duration_s == pytest.approx(frames / 30)
    assert motion.offsets_per_frame().shape == (frames, 3, 3)


@settings(max_examples=30, deadline=None)
@given(st.floats(1e-4, 10.0), st.booleans())
def test_non_unit_quaternions_are_rejected(error, shrink):
    quats = identity(2, 3)
    # Shrinking w by exactly 2 gives -1, a unit quaternion again: scale the norm instead.
    quats[1, 2, 0] = 1 / (1 + error) if shrink else 1 + error
    with pytest.raises(InvariantError, match="unit quaternions"):
        Motion(chain(), 30, np.zeros((2, 3)), quats)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_and_inf_are_rejected_in_every_motion_array(bad):
    root = np.zeros((2, 3))
    root[1, 1] = bad
    with pytest.raises(InvariantError, match="root_translation: expected finite"):
        Motion(chain(), 30, root, identity(2, 3))
    quats = identity(2, 3)
    quats[0, 1, 2] = bad
    with pytest.raises(InvariantError, match="local_rotations: expected finite"):
        Motion(chain(), 30, np.zeros((2, 3)), quats)
    trans = np.zeros((2, 3, 3))
    trans[1, 2, 0] = bad
    with pytest.raises(InvariantError, match="local_translations: expected finite"):
        Motion(chain(), 30, np.zeros((2, 3)), identity(2, 3), trans)


@pytest.mark.parametrize(
    "root, quats, trans, match",
    [
        (np.zeros((2, 3)), identity(2, 4), None, "local_rotations: expected shape"),
        (np.zeros((2, 3)), identity(3, 3), None, "local_rotations: expected shape"),
        (np.zeros((2, 2)), identity(2, 3), None, "root_translation: expected shape"),
        (np.zeros((0, 3)), identity(0, 3), None, "root_translation"),
        (np.zeros(3), identity(1, 3), None, "root_translation"),
        (np.zeros((2, 3)), identity(2, 3), np.zeros((2, 2, 3)), "local_translations: expected shape"),
    ],
)
def test_bad_motion_shapes_are_rejected(root, quats, trans, match):
    with pytest.raises(InvariantError, match=match):
        Motion(chain(), 30, root, quats, trans)


@pytest.mark.parametrize("fps", [0, -30, np.nan, np.inf])
def test_bad_frame_rates_are_rejected(fps):
    with pytest.raises(InvariantError, match="positive frame rate"):
        Motion(chain(), fps, np.zeros((1, 3)), identity(1, 3))


def test_motion_arrays_are_read_only_copies():
    root = np.zeros((1, 3))
    motion = Motion(chain(), 30, root, identity(1, 3))
    root[0, 0] = 5.0
    assert motion.root_translation[0, 0] == 0.0
    with pytest.raises(ValueError):
        motion.local_rotations[0, 0, 0] = 0.5


@pytest.mark.parametrize("with_offsets", [False, True])
def test_frames_cuts_every_per_frame_array_and_keeps_the_rest(with_offsets):
    rng = np.random.default_rng(7)
    quats = rng.normal(size=(10, 3, 4))
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    offsets = rng.normal(size=(10, 3, 3)) if with_offsets else None
    motion = Motion(chain(), 120, rng.normal(size=(10, 3)), quats, offsets)
    first = motion.frames(slice(0, 4))
    picked = motion.frames(np.array([9, 2]))
    assert first.num_frames == 4 and first.fps == 120 and first.skeleton is motion.skeleton
    np.testing.assert_array_equal(first.root_translation, motion.root_translation[:4])
    np.testing.assert_array_equal(picked.local_rotations, motion.local_rotations[[9, 2]])
    if with_offsets:
        np.testing.assert_array_equal(picked.local_translations, offsets[[9, 2]])
    else:
        assert picked.local_translations is None
