"""The end of a run: the final pose's errors, the `RetargetResult` and its `RunSummary`, whose
foot figures are measured on the result's geometry (`validation.foot_geometry`) beside the
source's."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from .. import __version__
from ..balance import centre_of_mass, support_margins
from ..coherence import largest_joint_turns
from ..effectors import effector_points_world, reported_effectors
from ..jointmap import SourceMap
from ..mjcf import KinematicTree
from ..mjcf import forward_kinematics as tree_fk
from ..result import RetargetResult
from ..skeleton import Motion
from ..summary import BalanceSummary, FootGeometry, HingeJumps, RunSummary, foot_geometry_summary, summarise
from ..validation.foot_geometry import hinge_jumps, measure_feet, measure_source_feet
from .state import RunContext, RunState, ready


@dataclass(frozen=True, eq=False)
class RunOutput:
    """What a run produced: the result, its summary, and the models it used."""

    result: RetargetResult
    summary: RunSummary
    tree: KinematicTree
    source_motion: Motion


def mapped_joint_turns(motion: Motion, source_map: SourceMap) -> np.ndarray:
    """(F-1,) largest local rotation change of the mapped source joints between frames [rad]."""
    mapped = sorted({motion.skeleton.index(n) for n in source_map.roles.values() if n in motion.skeleton.names})
    if motion.num_frames < 2 or not mapped:
        return np.zeros(max(motion.num_frames - 1, 0))
    return largest_joint_turns(motion, mapped)


def geometry_figures(
    model: mujoco.MjModel,
    result: RetargetResult,
    source_heels: np.ndarray,
    source_toes: np.ndarray,
    source_turns: np.ndarray,
) -> tuple[FootGeometry, HingeJumps]:
    """The summary's figures measured on the result's geometry (`validation.foot_geometry`): the
    feet of the result and of the scaled source (heels, toes (F, 2, 3) world [m]), and hinge
    jumps with the source's step (source_turns (F-1,) [rad])."""
    names = [result.info["foot_bodies"][0], result.info["foot_bodies"][1]]
    feet = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in names)
    target = measure_feet(model, result.qpos, result.fps, feet=feet)
    source = measure_source_feet(source_heels, source_toes, result.fps)
    return foot_geometry_summary(target, source), HingeJumps.from_dict(hinge_jumps(model, result.qpos, source_turns))


def report(run: RunContext, state: RunState, started: float) -> RunOutput:
    """The `RunOutput` of the solved state; `started` is the run's `time.perf_counter()` start
    (the summary's time covers the stages up to the final errors)."""
    tree, options, source_map, target_map = run.tree, run.options, run.source_map, run.target_map
    scaled, pose, feet = ready(state.scaled, "scaled"), ready(state.source, "source"), ready(state.feet, "feet")
    plan, problem, solved = ready(state.plan, "plan"), ready(state.problem, "problem"), ready(state.solved, "solved")
    src = scaled.motion
    ankles, toes, foot_bodies = list(pose.ankles), list(pose.toes), list(feet.bodies)
    qpos = solved.qpos
    xpos, xquat = tree_fk(tree, qpos)
    # Errors of the final pose at every effector's point, against the goals as set (not shifted).
    effectors = list(problem.effectors)
    points = effector_points_world(tree, effectors, xpos, xquat)
    error_m = np.linalg.norm(points - problem.target_pos, axis=-1) * problem.active
    names, errors, targets = reported_effectors(effectors, error_m, problem.target_pos, problem.active)
    elapsed = time.perf_counter() - started

    src_pos = pose.positions
    result = RetargetResult(
        fps=src.fps,
        qpos=qpos,
        joint_names=tree.joint_names,
        body_names=tree.body_names,
        body_parents=tree.body_parent,
        body_pos=xpos,
        body_quat=xquat,
        contacts=plan.contacts,
        support=plan.support,
        effector_names=tuple(names),
        effector_error=errors,
        effector_targets=targets,
        target_model=tree.model_path,
        target_sha256=tree.model_sha256,
        source_path=run.source_path,
        joint_map=source_map.name,
        source_names=src.skeleton.names,
        source_parents=src.skeleton.parents,
        source_pos=src_pos,
        info={
            "tool": f"retarget {__version__}",
            "source": run.source_path,
            "target_model": tree.model_path,
            "joint_map": source_map.name,
            "target_map": target_map.name,
            "options": options.describe(),
            "leg_ratio": scaled.leg_ratio,
            "foot_bodies": [tree.body_names[b] for b in foot_bodies],
            "source_foot_joints": {
                side: [src.skeleton.names[ankles[k]], src.skeleton.names[toes[k]]]
                for k, side in enumerate(("left", "right"))
            },
        },
    )
    flat_feet = ready(state.contacts, "contacts").flat_feet
    foot_geometry, jumps = geometry_figures(
        run.model, result, src_pos[:, ankles], src_pos[:, toes], mapped_joint_turns(src, source_map)
    )
    com = centre_of_mass(tree, xpos, xquat)
    margin = support_margins(plan, list(feet.outlines), com[:, :2])
    level = flat_feet and feet.can_level
    planted_soles = ("flat" if feet.can_level else "as flat as the leg reaches") if flat_feet else "phase mean"
    summary = summarise(
        result,
        tree,
        plan,
        src_pos[:, ankles],
        solved,
        pose.qpos,
        elapsed,
        foot_bodies,
        feet.rest_heights if level else None,
        pose.steps,
        foot_geometry=foot_geometry,
        hinge_jumps=jumps,
        dropped_reference_frame=state.dropped_reference_frame,
        flat_feet=level,
        planted_soles=planted_soles,
        balance=BalanceSummary.of(margin, options.balance),
        rolling=state.rolling,
    )
    result = replace(result, com_margin=margin, info={**result.info, "summary": summary.to_dict()})
    return RunOutput(result=result, summary=summary, tree=tree, source_motion=src)
