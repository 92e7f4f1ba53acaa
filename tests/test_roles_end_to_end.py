"""Every real clip, mapped with no --map, retargets onto the bundled humanoid with its limbs
pointing where the source's do.

Measured on the output: the direction of each limb segment (upper arm, forearm, thigh, shin,
pelvis to head, and right to left knee, ankle and wrist) on the target (result.body_pos) against the same segment of the scaled source
(result.source_pos), median over the frames. A wrong role turns a segment away: swapped sides
point the other way (cos ~ -1), a role shifted by one joint (a clavicle taken for the upper arm)
puts an arm segment at a right angle in any pose with the arms lowered. Elbows and knees are not
IK effectors, so a right map still leaves them some freedom; the bound is 60 degrees. The first
FRAMES frames of each clip keep the test short; they span at least four take-off blends
(`RunOptions.blend_s`, 0.1 s) at up to 120 fps, so a median is not that of one blend (Rokoko's
first 20 frames, 0.2 s at 100 fps, were mostly its right foot easing off its first plant while
the source's foot, 6-8 cm under its floor, moves away: knee-to-knee median cosine 0.42).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_roles_source import EXPECTED, synthetic

from retarget.io import load_clip
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.mjcf import compile_mjcf, load_model
from retarget.pipeline import RunOptions, retarget_motion
from retarget.resources import skeleton_path
from retarget.skeleton import Motion, Skeleton

FRAMES = 48  # 0.4 s at 120 fps
SEGMENTS = (
    tuple(
        (f"{side}_{a}", f"{side}_{b}")
        for side in ("left", "right")
        for a, b in (("shoulder", "elbow"), ("elbow", "wrist"), ("hip", "knee"), ("knee", "ankle"))
    )
    + (("pelvis", "head"),)
    + tuple((f"right_{part}", f"left_{part}") for part in ("knee", "ankle", "wrist"))
)
MIN_MEDIAN_COSINE = 0.5  # cos 60 degrees


@pytest.fixture(scope="module")
def humanoid():
    path = skeleton_path()
    tree = compile_mjcf(path)
    return (
        tree,
        load_model(path),
        load_target_map(tree),
        tomllib.loads(Path(str(path)[:-4] + ".toml").read_text())["roles"],
    )


def _first(motion: Motion, frames: int) -> Motion:
    local = None if motion.local_translations is None else motion.local_translations[:frames]
    return Motion(motion.skeleton, motion.fps, motion.root_translation[:frames], motion.local_rotations[:frames], local)


def limb_cosines(run, truth: dict, body_of: dict) -> dict[str, float]:
    """Median cosine per segment between the target and the source joints of `truth` (role ->
    joint as read from the file, not the map the run used)."""
    result = run.result
    src, bodies = list(result.source_names), list(result.body_names)
    out = {}
    for start, end in SEGMENTS:
        a = result.source_pos[:, src.index(truth[end])] - result.source_pos[:, src.index(truth[start])]
        b = result.body_pos[:, bodies.index(body_of[end])] - result.body_pos[:, bodies.index(body_of[start])]
        cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
        out[f"{start}-{end}"] = float(np.median(cos))
    return out


def _run(motion: Motion, humanoid, name: str, truth: dict, map_path=None):
    tree, model, target_map, body_of = humanoid
    source_map = resolve_source_map(motion, map_path)
    run = retarget_motion(motion, source_map, tree, target_map, model, RunOptions(), name)
    assert np.all(np.isfinite(run.result.qpos))
    return limb_cosines(run, truth, body_of)


@pytest.mark.parametrize("clip", sorted(EXPECTED))
def test_real_clip_retargets_with_limbs_where_the_source_has_them(shared_dir, humanoid, clip):
    motion = _first(load_clip(shared_dir / "mocap" / "bvh" / clip).motion, FRAMES)
    cosines = _run(motion, humanoid, clip, EXPECTED[clip])
    assert min(cosines.values()) >= MIN_MEDIAN_COSINE, cosines


def test_soma_style_clip_retargets(humanoid):
    motion = load_clip(Path(__file__).parent / "data" / "soma_style_apose.bvh").motion
    truth = {"pelvis": "Hips", "head": "Head"}
    for side in ("Left", "Right"):
        for role, joint in (
            ("shoulder", "Arm"),
            ("elbow", "ForeArm"),
            ("wrist", "Hand"),
            ("hip", "Leg"),
            ("knee", "Shin"),
            ("ankle", "Foot"),
        ):
            truth[f"{side.lower()}_{role}"] = side + joint
    cosines = _run(motion, humanoid, "soma", truth)
    assert min(cosines.values()) >= MIN_MEDIAN_COSINE, cosines


def test_rigify_like_rig_without_hands_retargets_with_end_site_wrists(humanoid):
    """Rigify names (issue example) and no hand joint: the forearm's End Site is the wrist."""
    rigify = {
        "root": "root",
        "pelvis": "pelvis",
        "spine": "spine",
        "chest": "spine.001",
        "neck": "neck",
        "head": "face",
        "head_top": "face_end",
    }
    for side, s in (("left", "L"), ("right", "R")):
        rigify.update(
            {
                f"{side}_collar": f"shoulder.{s}",
                f"{side}_shoulder": f"upper_arm.{s}",
                f"{side}_elbow": f"forearm.{s}",
                f"{side}_elbow_cut": f"forearm.{s}_end",
                f"{side}_hip": f"thigh.{s}",
                f"{side}_knee": f"shin.{s}",
                f"{side}_ankle": f"foot.{s}",
                f"{side}_toe": f"toe.{s}",
                f"{side}_toe_tip": f"toe.{s}_end",
            }
        )
    hands = {f"{s}_{p}" for s in ("left", "right") for p in ("wrist", "finger", "finger_tip", "thumb", "thumb_tip")}
    names, parents, positions, end_site, keys = synthetic(rigify, drop=hands)
    offsets = positions - positions[np.maximum(parents, 0)]
    offsets[0] = 0.0
    skeleton = Skeleton(tuple(names), np.array(parents), offsets, np.array(end_site))
    rng = np.random.default_rng(3)
    angles = rng.normal(0.0, 0.08, (FRAMES, len(names), 3)) * ~np.array(end_site)[None, :, None]
    from scipy.spatial.transform import Rotation

    quats = Rotation.from_rotvec(angles.reshape(-1, 3)).as_quat(scalar_first=True).reshape(FRAMES, len(names), 4)
    root = np.zeros((FRAMES, 3))
    root[:, 0] = np.linspace(0.0, 0.3, FRAMES)
    motion = Motion(skeleton, 30.0, root, quats)
    found = resolve_source_map(motion)
    assert found.roles["left_wrist"] == "forearm.L_end" and found.roles["right_wrist"] == "forearm.R_end"
    assert found.roles["left_hip"] == "thigh.L" and found.roles["head"] == "face"
    cosines = _run(
        motion,
        humanoid,
        "rigify",
        {k: rigify[k] for k in rigify if k in found.roles}
        | {f"{s}_wrist": f"forearm.{c}_end" for s, c in (("left", "L"), ("right", "R"))},
    )
    assert min(cosines.values()) >= MIN_MEDIAN_COSINE, cosines


def test_a_wrong_map_fails_this_measure(humanoid, tmp_path):
    """The measure can fail: legs swapped and the left arm shifted by one joint in a --map."""
    shifted = tmp_path / "wrong.toml"
    shifted.write_text(
        "\n".join(
            ["[roles]"]
            + [
                f'{role} = "mixamorig:{joint}"'
                for role, joint in (
                    ("left_collar", "Spine2"),
                    ("left_shoulder", "LeftShoulder"),
                    ("left_elbow", "LeftArm"),
                    ("left_wrist", "LeftForeArm"),
                    ("right_hip", "LeftUpLeg"),
                    ("right_knee", "LeftLeg"),
                    ("right_ankle", "LeftFoot"),
                    ("right_toe", "LeftToeBase"),
                    ("left_hip", "RightUpLeg"),
                    ("left_knee", "RightLeg"),
                    ("left_ankle", "RightFoot"),
                    ("left_toe", "RightToeBase"),
                )
            ]
        )
        + "\n"
    )
    motion = _first(load_clip(Path(__file__).parent / "data" / "mixamo_free_lf.bvh").motion, FRAMES)
    truth = EXPECTED["mixamo_free_lf.bvh"]
    right = _run(motion, humanoid, "mixamo", truth)
    wrong = _run(motion, humanoid, "mixamo", truth, shifted)
    assert min(right.values()) >= MIN_MEDIAN_COSINE
    assert wrong["right_knee-left_knee"] < 0 and wrong["right_ankle-left_ankle"] < 0, wrong  # legs swapped
    assert wrong["left_shoulder-left_elbow"] < MIN_MEDIAN_COSINE, wrong  # upper arm one joint off
