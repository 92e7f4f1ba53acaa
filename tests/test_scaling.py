"""Limb-length scaling: segment lengths match the target, identity at ratio 1, feet stay down."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from retarget.contacts import detect_feet_contacts, estimate_ground_height
from retarget.errors import JointMapError
from retarget.io.bvh import load_bvh
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.kinematics import forward_kinematics
from retarget.mjcf import compile_mjcf
from retarget.rolepairs import rest_positions
from retarget.scaling import scale_source, stance_height_offset
from retarget.selfmodel import skeleton_tree
from retarget.skeleton import Motion, Skeleton

LIMB_SEGMENTS = [
    f"{s}_{a}->{s}_{b}"
    for s in ("left", "right")
    for a, b in (("hip", "knee"), ("knee", "ankle"), ("shoulder", "elbow"), ("elbow", "wrist"))
]


@pytest.fixture(scope="module")
def cmu(repo_dir):
    clip = load_bvh(repo_dir / "mocap_samples" / "cmu_01_01_walk.bvh")
    return clip, resolve_source_map(clip.skeleton.names)


@pytest.fixture(scope="module", params=["humanoid.xml", "mujoco_humanoid.xml"])
def target(request, repo_dir):
    tree = compile_mjcf(repo_dir / "skeletons" / request.param)
    return tree, load_target_map(tree)


def _distance(pos, skeleton, smap, key):
    a, b = key.split("->")
    return np.linalg.norm(
        pos[..., skeleton.index(smap.roles[b]), :] - pos[..., skeleton.index(smap.roles[a]), :], axis=-1
    )


def test_segment_lengths_equal_the_targets(cmu, target):
    clip, smap = cmu
    tree, tmap = target
    scaled = scale_source(clip.motion, smap, tree, tmap)
    rest = rest_positions(scaled.motion.skeleton, scaled.motion.skeleton.offsets)
    assert set(LIMB_SEGMENTS) <= set(scaled.segment_lengths_m)
    for key, (_, target_len) in scaled.segment_lengths_m.items():
        assert _distance(rest, clip.skeleton, smap, key) == pytest.approx(target_len, abs=1e-9), key
    pos, _ = forward_kinematics(scaled.motion)
    for key in LIMB_SEGMENTS:  # one bone each: the length holds in every frame
        np.testing.assert_allclose(
            _distance(pos, clip.skeleton, smap, key), scaled.segment_lengths_m[key][1], atol=1e-9, err_msg=key
        )
    assert 0.8 < scaled.leg_ratio < 1.2


def _self_map(skeleton):
    return SimpleNamespace(
        roles={
            "pelvis": "Hips",
            "left_hip": "LeftUpLeg",
            "left_knee": "LeftLeg",
            "left_ankle": "LeftFoot",
            "left_toe": "LeftToeBase",
            "right_hip": "RightUpLeg",
            "right_knee": "RightLeg",
            "right_ankle": "RightFoot",
            "right_toe": "RightToeBase",
            "spine": "Spine",
            "chest": "Spine1",
            "head": "Head",
            "left_shoulder": "LeftArm",
            "left_elbow": "LeftForeArm",
            "left_wrist": "LeftHand",
            "right_shoulder": "RightArm",
            "right_elbow": "RightForeArm",
            "right_wrist": "RightHand",
        }
    )


def test_scaling_onto_itself_changes_nothing_but_the_ground(cmu):
    clip, _ = cmu
    motion = clip.motion
    _, tree = skeleton_tree(clip.skeleton)
    roles = _self_map(clip.skeleton)
    scaled = scale_source(motion, roles, tree, roles)
    # The self model's MJCF carries 12 significant digits: ratios are 1 to about 1e-11.
    assert all(r == pytest.approx(1.0, abs=1e-9) for r in scaled.segment_ratios.values())
    assert scaled.leg_ratio == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(scaled.motion.skeleton.offsets, clip.skeleton.offsets, atol=1e-9)
    np.testing.assert_allclose(scaled.motion.local_rotations, motion.local_rotations, atol=1e-15)
    drop = np.array([0.0, 0.0, scaled.source_ground_height])
    np.testing.assert_allclose(scaled.motion.root_translation, motion.root_translation - drop, atol=1e-9)
    assert abs(scaled.vertical_shift) < 1e-9


def test_uniformly_larger_target_scales_the_whole_clip(cmu):
    clip, _ = cmu
    motion = Motion(
        clip.skeleton, clip.motion.fps, clip.motion.root_translation[:200], clip.motion.local_rotations[:200]
    )
    bigger = Skeleton(clip.skeleton.names, clip.skeleton.parents, 1.2 * clip.skeleton.offsets, clip.skeleton.end_site)
    _, tree = skeleton_tree(bigger)
    roles = _self_map(clip.skeleton)
    scaled = scale_source(motion, roles, tree, roles)
    assert scaled.leg_ratio == pytest.approx(1.2, abs=1e-9)
    before, _ = forward_kinematics(motion)
    after, _ = forward_kinematics(scaled.motion)
    expected = 1.2 * (before - np.array([0.0, 0.0, scaled.source_ground_height]))
    np.testing.assert_allclose(after, expected, atol=1e-9)


def test_feet_at_contacts_stay_on_the_ground(cmu, repo_dir):
    clip, smap = cmu
    tree = compile_mjcf(repo_dir / "skeletons" / "humanoid.xml")
    scaled = scale_source(clip.motion, smap, tree, load_target_map(tree))
    skel = clip.skeleton
    heel_toe = [skel.index(n) for n in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")]
    # Ankle, toe and toe tip of each foot.
    feet = [
        [j for j in range(skel.num_joints) if skel.names[j].startswith((f"{s}Foot", f"{s}Toe"))]
        for s in ("Left", "Right")
    ]
    heights = {}
    for label, motion, ground in (("source", clip.motion, scaled.source_ground_height), ("scaled", scaled.motion, 0.0)):
        pos, _ = forward_kinematics(motion)
        assert estimate_ground_height(pos[:, feet[0] + feet[1]]) == pytest.approx(ground, abs=1e-9)
        contacts = detect_feet_contacts(
            pos[:, heel_toe[0::2]], pos[:, heel_toe[1::2]], motion.fps, ground_height=ground
        ).contacts
        heights[label] = [
            np.percentile(pos[contacts[:, s]][:, feet[s], 2].min(axis=1) - ground, [5, 50, 95]) for s in (0, 1)
        ]
    for side in (0, 1):
        low, median, high = heights["scaled"][side]
        # Lowest foot point (a toe tip) during contact: within -5 mm .. +5 cm of the floor, its
        # median within 1.2 cm of the source's height above its own ground.
        assert -0.005 <= low and high <= 0.05, heights["scaled"][side]
        assert abs(median - heights["source"][side][1]) < 0.012


def test_pelvis_must_be_mapped(cmu, target):
    clip, smap = cmu
    tree, tmap = target
    no_pelvis = SimpleNamespace(roles={r: n for r, n in smap.roles.items() if r != "pelvis"})
    with pytest.raises(JointMapError):
        scale_source(clip.motion, no_pelvis, tree, tmap)


def test_stance_height_offset_matches_planted_ankles_to_the_targets():
    contacts = np.array([[True, False], [True, True], [False, True], [False, False]])
    ankle_z = np.array([[0.08, 0.30], [0.09, 0.07], [0.20, 0.08], [0.25, 0.25]])  # m
    target = np.array([0.03, 0.03])
    # Left stands at median 0.085, right at 0.075: lower the clip by the mean of 0.055 and 0.045.
    assert stance_height_offset(contacts, ankle_z, target) == pytest.approx(-0.05, abs=1e-12)
    assert stance_height_offset(np.zeros((4, 2), bool), ankle_z, target) == 0.0
