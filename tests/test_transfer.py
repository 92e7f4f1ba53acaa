"""Rest alignment and rotation transfer: exact round trips, bone directions, A-pose vs T-pose."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.conventions import matrix_to_quat, quat_to_matrix
from retarget.io.bvh import load_bvh
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.kinematics import forward_kinematics
from retarget.mjcf import HINGE, compile_mjcf
from retarget.mjcf import forward_kinematics as tree_fk
from retarget.scaling import scale_source
from retarget.selfmodel import skeleton_tree
from retarget.skeleton import Motion, Skeleton
from retarget.transfer import align_rest_poses, transfer_rotations

LIMBS = [
    (f"{s}_{a}", f"{s}_{b}")
    for s in ("left", "right")
    for a, b in (("hip", "knee"), ("knee", "ankle"), ("shoulder", "elbow"), ("elbow", "wrist"))
]


@pytest.fixture(scope="module")
def humanoid(repo_dir):
    tree = compile_mjcf(repo_dir / "skeletons" / "humanoid.xml")
    return tree, load_target_map(tree)


@pytest.fixture(scope="module")
def mujoco_humanoid(repo_dir):
    tree = compile_mjcf(repo_dir / "skeletons" / "mujoco_humanoid.xml")
    return tree, load_target_map(tree)


@pytest.fixture(scope="module")
def cmu(repo_dir):
    clip = load_bvh(repo_dir / "mocap_samples" / "cmu_01_01_walk.bvh")
    return clip, resolve_source_map(clip.skeleton.names)


def _unit_vector(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def source_from_target(tree, qpos, fps=30.0, offsets_override=None):
    """A source whose joints are the target's bodies (offsets from the rest FK), posed as qpos."""
    pos0, quat0 = tree_fk(tree, tree.qpos0[None])
    pos0, rot0 = pos0[0], quat_to_matrix(quat0[0])
    bodies = list(range(1, tree.num_bodies))
    parents = [-1 if tree.body_parent[b] == 0 else bodies.index(tree.body_parent[b]) for b in bodies]
    offsets = np.array([np.zeros(3) if p < 0 else pos0[b] - pos0[bodies[p]] for b, p in zip(bodies, parents)])
    if offsets_override:
        for name, value in offsets_override.items():
            offsets[bodies.index(tree.body(name))] = value
    skeleton = Skeleton([tree.body_names[b] for b in bodies], np.array(parents), offsets)
    pos, quat = tree_fk(tree, qpos)
    world = quat_to_matrix(quat)[:, bodies] @ np.swapaxes(rot0[bodies], 1, 2)  # identity at qpos0
    local = world.copy()
    for i, p in enumerate(parents):
        if p >= 0:
            local[:, i] = np.swapaxes(world[:, p], 1, 2) @ world[:, i]
    return Motion(skeleton, fps, pos[:, bodies[0]], matrix_to_quat(local))


def random_qpos(tree, frames, seed):
    rng = np.random.default_rng(seed)
    qpos = np.tile(tree.qpos0, (frames, 1))
    for j in np.flatnonzero(tree.jnt_type == HINGE):
        lo, hi = tree.jnt_range[j]
        qpos[:, tree.jnt_qposadr[j]] = rng.uniform(lo, hi, frames)
    free = tree.root_free_joint()
    adr = tree.jnt_qposadr[free]
    qpos[:, adr : adr + 3] = rng.normal(0.0, 1.0, (frames, 3))
    quat = rng.normal(size=(frames, 4))
    qpos[:, adr + 3 : adr + 7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return qpos


def same_names(target_map):
    return SimpleNamespace(roles=dict(target_map.roles))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_source_built_from_the_humanoid_reproduces_random_qpos(humanoid, seed):
    tree, tmap = humanoid
    qpos = random_qpos(tree, 400, seed)
    source = source_from_target(tree, qpos)
    alignment = align_rest_poses(source.skeleton, same_names(tmap), tree, tmap)
    out = transfer_rotations(source, alignment, tree)
    hinges = tree.jnt_qposadr[tree.jnt_type == HINGE]
    np.testing.assert_allclose(out[:, hinges], qpos[:, hinges], atol=1e-6)  # rad
    np.testing.assert_allclose(out[:, :3], qpos[:, :3], atol=1e-9)  # m
    dots = np.abs(np.sum(out[:, 3:7] * qpos[:, 3:7], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_every_body_mapped_on_mujoco_humanoid_reproduces_hinges(mujoco_humanoid):
    tree, tmap = mujoco_humanoid
    roles = dict(tmap.roles)
    roles.update({n: n for n in tree.body_names[1:] if n not in roles.values()})
    full = SimpleNamespace(roles=roles)
    qpos = random_qpos(tree, 400, 5)
    source = source_from_target(tree, qpos)
    out = transfer_rotations(source, align_rest_poses(source.skeleton, full, tree, full), tree)
    hinges = tree.jnt_qposadr[tree.jnt_type == HINGE]
    # Non-orthogonal 2-hinge shoulders and the (1, 0, .5) ankle axis included.
    np.testing.assert_allclose(out[:, hinges], qpos[:, hinges], atol=1e-6)


def _bone_angles_deg(clip, smap, scaled_motion, tree, tmap, qpos, roles):
    src, _ = forward_kinematics(scaled_motion)
    tgt, _ = tree_fk(tree, qpos)
    skel = clip.skeleton
    ds = src[:, skel.index(smap.roles[roles[1]])] - src[:, skel.index(smap.roles[roles[0]])]
    dt = tgt[:, tree.body(tmap.roles[roles[1]])] - tgt[:, tree.body(tmap.roles[roles[0]])]
    cos = np.sum(ds * dt, axis=1) / (np.linalg.norm(ds, axis=1) * np.linalg.norm(dt, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _at_limit(tree, qpos, body_names):
    """(F,) frames where a hinge of one of the bodies sits on its range limit."""
    hit = np.zeros(qpos.shape[0], bool)
    for name in body_names:
        b = tree.body(name)
        for j in range(tree.body_jntadr[b], tree.body_jntadr[b] + tree.body_jntnum[b]):
            v = qpos[:, tree.jnt_qposadr[j]]
            hit |= (np.abs(v - tree.jnt_range[j, 0]) < 1e-9) | (np.abs(v - tree.jnt_range[j, 1]) < 1e-9)
    return hit


def test_cmu_onto_humanoid_keeps_limb_directions(cmu, humanoid):
    clip, smap = cmu
    tree, tmap = humanoid
    scaled = scale_source(clip.motion, smap, tree, tmap)
    alignment = align_rest_poses(scaled.motion.skeleton, smap, tree, tmap)
    qpos = transfer_rotations(scaled.motion, alignment, tree)
    assert np.all(np.isfinite(qpos))
    hinges = np.flatnonzero(tree.jnt_type == HINGE)
    values = qpos[:, tree.jnt_qposadr[hinges]]
    assert np.all(values >= tree.jnt_range[hinges, 0] - 1e-12) and np.all(values <= tree.jnt_range[hinges, 1] + 1e-12)
    for roles in LIMBS:
        angle = _bone_angles_deg(clip, smap, scaled.motion, tree, tmap, qpos, roles)
        chain = [tmap.roles[r] for r in roles] + (
            [tmap.roles[roles[0].replace("elbow", "shoulder")]] if "elbow" in roles[0] else []
        )
        free = ~_at_limit(tree, qpos, chain)
        # 3-DoF hips/shoulders are exact; the 1-hinge knee/elbow after the bend-plane twist of the
        # parent is exact unless the limb is nearly straight (plane undefined): max 4 deg.
        assert np.median(angle[free]) < 0.5, roles
        assert np.max(angle[free]) < 4.0, roles
    # The target's hips sit on the scaled source's hips.
    src, _ = forward_kinematics(scaled.motion)
    tgt, _ = tree_fk(tree, qpos)
    mid_s = 0.5 * (src[:, clip.skeleton.index("LeftUpLeg")] + src[:, clip.skeleton.index("RightUpLeg")])
    mid_t = 0.5 * (tgt[:, tree.body(tmap.roles["left_hip"])] + tgt[:, tree.body(tmap.roles["right_hip"])])
    np.testing.assert_allclose(mid_t, mid_s, atol=1e-9)


def test_cmu_onto_mujoco_humanoid_hinge_only_hips(cmu, mujoco_humanoid):
    clip, smap = cmu
    tree, tmap = mujoco_humanoid
    scaled = scale_source(clip.motion, smap, tree, tmap)
    qpos = transfer_rotations(scaled.motion, align_rest_poses(scaled.motion.skeleton, smap, tree, tmap), tree)
    assert np.all(np.isfinite(qpos))
    # Knee/ankle joint anchors move the body origins (about 2 deg), the knee range ends at
    # +2 deg and the 2-hinge shoulder cannot twist the upper arm, so the elbow plane is lost.
    tolerances = {"hip": 4.0, "knee": 12.0, "shoulder": 15.0}
    for roles in LIMBS:
        kind = roles[0].split("_")[1]
        angle = _bone_angles_deg(clip, smap, scaled.motion, tree, tmap, qpos, roles)
        if kind in tolerances:
            assert np.median(angle) < tolerances[kind] / 2 and np.percentile(angle, 95) < tolerances[kind], roles


def test_a_pose_source_drives_a_t_pose_target_to_arms_45_degrees_down(humanoid):
    tree, tmap = humanoid
    # Source rest pose: the humanoid with both arms hanging 45 deg below horizontal.
    down = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for body in (f"{side}_forearm", f"{side}_hand"):
            length = np.linalg.norm(tree.body_pos[tree.body(body)])
            down[body] = length * np.array([0.0, sign * np.sqrt(0.5), -np.sqrt(0.5)])
    rest = np.tile(tree.qpos0, (1, 1))
    source = source_from_target(tree, rest, offsets_override=down)
    alignment = align_rest_poses(source.skeleton, same_names(tmap), tree, tmap)
    qpos = transfer_rotations(source, alignment, tree)
    pos, _ = tree_fk(tree, qpos)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for a, b in ((f"{side}_upper_arm", f"{side}_forearm"), (f"{side}_forearm", f"{side}_hand")):
            d = pos[0, tree.body(b)] - pos[0, tree.body(a)]
            np.testing.assert_allclose(d / np.linalg.norm(d), [0.0, sign * np.sqrt(0.5), -np.sqrt(0.5)], atol=1e-9)
    # The legs and trunk stay in their rest pose.
    hips = [tree.jnt_qposadr[tree.joint(n)] for n in ("left_hip_flexion", "left_knee", "chest_flexion")]
    np.testing.assert_allclose(qpos[0, hips], 0.0, atol=1e-9)


def test_ball_joints_take_the_rotation(cmu):
    clip, _ = cmu
    _, tree = skeleton_tree(clip.skeleton)
    motion = Motion(
        clip.skeleton, clip.motion.fps, clip.motion.root_translation[:300], clip.motion.local_rotations[:300]
    )
    names = {n: n for n, end in zip(clip.skeleton.names, clip.skeleton.end_site) if not end}
    names.update(
        pelvis="Hips",
        left_hip="LeftUpLeg",
        right_hip="RightUpLeg",
        left_knee="LeftLeg",
        left_ankle="LeftFoot",
        chest="Spine1",
        left_shoulder="LeftArm",
        left_elbow="LeftForeArm",
    )
    roles = SimpleNamespace(roles=names)
    qpos = transfer_rotations(motion, align_rest_poses(clip.skeleton, roles, tree, roles), tree)
    src, _ = forward_kinematics(motion)
    tgt, _ = tree_fk(tree, qpos)
    for name in ("LeftLeg", "LeftFoot", "LeftForeArm", "Head"):
        np.testing.assert_allclose(tgt[:, tree.body(name)], src[:, clip.skeleton.index(name)], atol=1e-6)


def test_a_rest_pose_that_gets_a_limb_twist_wrong_is_corrected_from_the_clips_bend_planes(humanoid):
    """A source whose rest pose cannot show the upper arm's twist (Bandai: every bone along local
    X) aligns it wrongly; the frames where the elbow bends show the true twist."""
    tree, tmap = humanoid
    frames = 60
    qpos = np.tile(tree.qpos0, (frames, 1))
    elbow = tree.jnt_qposadr[tree.joint("right_elbow")]
    rotation = tree.jnt_qposadr[tree.joint("right_shoulder_rotation")]
    qpos[:, elbow] = np.linspace(1.2, 0.0, frames)  # bent, then straightening through the fade band
    qpos[:, rotation] = 0.4
    source = source_from_target(tree, qpos)
    good = align_rest_poses(source.skeleton, same_names(tmap), tree, tmap)
    role = "right_shoulder"
    bone = _unit_vector(tree.body_pos[tree.body("right_forearm")])  # the upper arm in its own frame
    twist = Rotation.from_rotvec(np.radians(150.0) * bone).as_matrix()
    wrong = replace(good, offsets={**good.offsets, role: good.offsets[role] @ twist})
    out = transfer_rotations(source, wrong, tree)
    np.testing.assert_allclose(out[:, rotation], 0.4, atol=1e-6)  # rad, straight frames included
    np.testing.assert_allclose(out[:, elbow], qpos[:, elbow], atol=1e-6)


def test_bandai_arms_turn_as_smoothly_as_the_source(shared_dir, humanoid, mujoco_humanoid):
    clip = load_bvh(shared_dir / "mocap/bvh/bandai_walk_6ch.bvh")
    smap = resolve_source_map(clip.skeleton.names)
    for tree, tmap in (humanoid, mujoco_humanoid):
        scaled = scale_source(clip.motion, smap, tree, tmap)
        qpos = transfer_rotations(scaled.motion, align_rest_poses(scaled.motion.skeleton, smap, tree, tmap), tree)
        arms = [j for j, n in enumerate(tree.joint_names) if "shoulder" in n or "elbow" in n]
        steps = np.abs(np.diff(qpos[:, tree.jnt_qposadr[arms]], axis=0))
        assert steps.max() < 0.3, tree.model_path  # rad per frame at 30 fps; the source's arms turn <= 0.1
