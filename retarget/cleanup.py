"""`retarget cleanup`: plant a clip's feet on its own skeleton and write it back as BVH.

The same machinery as `run`, with the source skeleton compiled as its own MuJoCo target
(`selfmodel`): contacts are detected, planted feet become the fixed base of the solve, legs and
pelvis are re-solved, and the upper body keeps its rotations. The output keeps the input's
hierarchy, channel layout, units and up axis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .contacts import foot_skate
from .io.bvh import BvhClip, load_bvh, save_bvh_clip
from .jointmap import TargetMap, resolve_source_map
from .kinematics import forward_kinematics
from .pipeline import FOOT_ROLES, RunOptions, retarget_motion
from .selfmodel import motion_to_qpos, qpos_to_motion, skeleton_tree
from .skeleton import Motion


@dataclass(frozen=True, eq=False)
class CleanupOutput:
    """The cleaned clip and its figures: skate before/after per foot [cm/s] and the run summary."""

    clip: BvhClip
    motion: Motion
    summary: dict


def cleanup_motion(
    clip: BvhClip,
    map_path: str | None = None,
    options: RunOptions | None = None,
    before_solve: Callable[[], None] | None = None,
) -> CleanupOutput:
    """Plant the feet of `clip` on its own skeleton (`before_solve`: as in `retarget_clip`)."""
    motion = clip.motion
    offsets = np.median(motion.offsets_per_frame(), axis=0)
    model, tree = skeleton_tree(motion.skeleton, offsets)
    source_map = resolve_source_map(motion, map_path)
    if before_solve is not None:
        before_solve()
    target_map = TargetMap(name="self", path="", roles=dict(source_map.roles))
    options = replace(
        options or RunOptions(),
        upper_body=False,
        flat_feet=False,
        reach_windows=False,
        comfort_regions=False,
        drop_reference_frame=False,
    )
    run = retarget_motion(
        motion,
        source_map,
        tree,
        target_map,
        model,
        options,
        clip.path,
        initial_qpos=lambda scaled: motion_to_qpos(scaled, tree),
    )
    qpos = np.array(run.result.qpos)
    root_adr = tree.jnt_qposadr[tree.root_free_joint()]
    # Back onto the clip's own ground: the run worked on the clip shifted to z = 0 (scale 1).
    qpos[:, root_adr : root_adr + 3] -= run.source_motion.root_translation - motion.root_translation
    cleaned = qpos_to_motion(qpos, tree, motion)
    cleaned = replace(cleaned, local_translations=motion.local_translations)

    before, _ = forward_kinematics(motion)
    after, _ = forward_kinematics(cleaned)
    ankles = [motion.skeleton.index(source_map.roles[r]) for r in FOOT_ROLES]
    skate = {}
    for k, side in enumerate(("left", "right")):
        mask = run.result.contacts[:, k]
        skate[side] = {
            "skate_before_cm_s": round(foot_skate(before[:, ankles[k]], mask, motion.fps) * 100, 4),
            "skate_after_cm_s": round(foot_skate(after[:, ankles[k]], mask, motion.fps) * 100, 4),
        }
    summary = {**run.summary.to_dict(), "cleanup": skate}
    return CleanupOutput(clip=clip, motion=cleaned, summary=summary)


def cleanup_file(
    path: str | Path,
    output: str | Path,
    scale: float | None = None,
    up: str | None = None,
    map_path: str | None = None,
    options: RunOptions | None = None,
    before_solve: Callable[[], None] | None = None,
) -> CleanupOutput:
    """Read BVH `path`, plant its feet, write BVH `output` with the same layout (atomically)."""
    clip = load_bvh(path, scale=scale, up=up)
    out = cleanup_motion(clip, map_path, options, before_solve)
    save_bvh_clip(output, replace(clip, motion=out.motion))
    return out
