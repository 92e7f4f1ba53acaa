"""Temporal coherence of a clip: a leading reference frame, the source's own joint steps, and how
far each joint may step from frame to frame (the passes that repair a solved clip are in
`retarget.stages.coherence`)."""

from __future__ import annotations

import numpy as np

from .mjcf import KinematicTree, scalar_joint_columns
from .skeleton import Motion

#: Per-frame joint-step limit (paper 10: clamp large angular displacements between updates):
#: at most this many radians per frame, nor faster than MAX_JOINT_SPEED_RAD_S (under the
#: validator's 40 rad/s), unless the source itself moves faster (`source_steps`); joints off the
#: legs may also move at most DEVIATION_SPEED_RAD_S faster than the source (an arm reaching a
#: goal need not swing, while legs must follow the planted feet).
MAX_JOINT_STEP_RAD = 0.3
MAX_JOINT_SPEED_RAD_S = 36.0
DEVIATION_SPEED_RAD_S = 12.0


def leg_bodies(tree: KinematicTree, foot_bodies: list[int]) -> set[int]:
    """Bodies on the paths from the root to each foot, and the feet's subtrees: their joints
    carry the planted feet."""
    legs: set[int] = set()
    for foot in foot_bodies:
        legs |= {int(b) for b in tree.chain_to_world(foot)} | {int(b) for b in tree.subtree(foot)}
    return legs - {0}


#: Euler-type hinge angles may turn faster than the joint's rotation does; a transfer step up to
#: this many times the source's largest joint turn in that frame counts as the source's motion.
SOURCE_STEP_FACTOR = 2.0


def source_steps(tree: KinematicTree, qpos_transfer: np.ndarray, motion: Motion) -> np.ndarray:
    """(F-1, C) step of each hinge/slide column that the source's own motion accounts for: the
    rotation transfer's step, but no more than SOURCE_STEP_FACTOR times the source's largest
    joint turn in that frame (a transfer that flips a decomposition branch while the source
    barely moves is not the source's motion)."""
    cols, _ = scalar_joint_columns(tree)
    transfer = np.abs(np.diff(qpos_transfer[:, cols], axis=0))
    return np.minimum(transfer, SOURCE_STEP_FACTOR * largest_joint_turns(motion)[:, None])


def largest_joint_turns(motion: Motion, joints: list[int] | None = None) -> np.ndarray:
    """(F-1,) largest local joint rotation between consecutive frames [rad] (of `joints` only
    when given)."""
    q = motion.local_rotations if joints is None else motion.local_rotations[:, joints]
    dots = np.abs(np.sum(q[1:] * q[:-1], axis=-1)).clip(0.0, 1.0)
    return 2.0 * np.arccos(dots).max(axis=1, initial=0.0)


def joint_step_allowance(source: np.ndarray, fps: float, upper: np.ndarray) -> np.ndarray:
    """(F-1, C) largest step each joint column may take per frame: MAX_JOINT_STEP_RAD (or
    MAX_JOINT_SPEED_RAD_S at low frame rates), or the source's own step (`source_steps`) where
    it moves faster. Upper-body columns (`upper`, (C,) bool) may in addition move away from the
    source's step by at most DEVIATION_SPEED_RAD_S."""
    limit = min(MAX_JOINT_STEP_RAD, MAX_JOINT_SPEED_RAD_S / fps)
    capped = np.where(upper, np.minimum(limit, source + DEVIATION_SPEED_RAD_S / fps), limit)
    return np.maximum(source, capped)


#: Frame 0 is a reference pose, not motion, when some joint turns by more than this between
#: frames 0 and 1 while no later step of the clip comes near it.
REFERENCE_JUMP_RAD = 1.0
MOTION_STEP_RAD = 0.35


def leading_reference_frame(motion: Motion) -> bool:
    """True when frame 0 is a pose added before the motion (a T-pose), not part of it."""
    if motion.num_frames < 3:
        return False
    steps = largest_joint_turns(motion)
    return bool(steps[0] > REFERENCE_JUMP_RAD and np.percentile(steps[1:], 99.9) < MOTION_STEP_RAD)


def without_first_frame(motion: Motion) -> Motion:
    return motion.frames(slice(1, None))
