"""The source side of a run: drop a leading reference pose, scale the clip to the target, and
pose the target by rotation transfer (the initial guess of every frame)."""

from __future__ import annotations

from dataclasses import replace

from ..coherence import leading_reference_frame, source_steps, without_first_frame
from ..effectors import role_joint
from ..jointmap import SourceMap
from ..kinematics import forward_kinematics_matrices
from ..mjcf import forward_kinematics as tree_fk
from ..scaling import scale_source
from ..skeleton import Motion
from ..transfer import align_rest_poses, transfer_rotations
from .state import RunContext, RunState, SourcePose, ready

FOOT_ROLES = ("left_ankle", "right_ankle")
TOE_ROLES = ("left_toe", "right_toe")


def drop_reference_frame(run: RunContext, state: RunState) -> RunState:
    """Without a leading frame that is a reference pose (a T-pose that many CMU conversions put
    at frame 0) rather than motion (`options.drop_reference_frame`)."""
    motion = ready(state.motion, "motion")
    if not (run.options.drop_reference_frame and leading_reference_frame(motion)):
        return state
    return replace(state, motion=without_first_frame(motion), dropped_reference_frame=True)


def scale_to_target(run: RunContext, state: RunState) -> RunState:
    """The clip scaled to the target's limb lengths, its ground at z = 0 (`scale_source`)."""
    return replace(state, scaled=scale_source(ready(state.motion, "motion"), run.source_map, run.tree, run.target_map))


def toe_joint(motion: Motion, source_map: SourceMap, foot_role: str, toe_role: str) -> int:
    """The source's toe joint of a foot: the mapped toe, else the ankle's first child (else the ankle)."""
    if toe_role in source_map.roles:
        return role_joint(motion, source_map, toe_role)
    ankle = role_joint(motion, source_map, foot_role)
    children = motion.skeleton.children(ankle)
    return children[0] if children else ankle


def transfer_pose(run: RunContext, state: RunState) -> RunState:
    """The scaled source's joints and the target posed by rest-pose alignment and rotation
    transfer (or `run.initial_qpos`)."""
    src = ready(state.scaled, "scaled").motion
    world = forward_kinematics_matrices(src)
    positions = world[0]
    if run.initial_qpos is None:
        alignment = align_rest_poses(src.skeleton, run.source_map, run.tree, run.target_map)
        qpos = transfer_rotations(src, alignment, run.tree, world)
    else:
        qpos = run.initial_qpos(src)
    body_pos, body_quat = tree_fk(run.tree, qpos)
    ankles = tuple(role_joint(src, run.source_map, r) for r in FOOT_ROLES)
    toes = tuple(toe_joint(src, run.source_map, f, t) for f, t in zip(FOOT_ROLES, TOE_ROLES))
    pose = SourcePose(
        positions=positions,
        ankles=ankles,
        toes=toes,
        qpos=qpos,
        body_pos=body_pos,
        body_quat=body_quat,
        steps=source_steps(run.tree, qpos, src),
    )
    return replace(state, source=pose)
