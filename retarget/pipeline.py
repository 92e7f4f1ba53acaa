"""`retarget run`: a clip onto a MuJoCo model, end to end, as the ordered list of its stages.

Each stage is a function `(RunContext, RunState) -> RunState` (`retarget.stages`); `STAGES` is
the order of `run` and `cleanup`, and `report` turns the final state into the result and its
summary. Default priority (paper 9.1): support foot (the base) > swing foot > pelvis > head > hands.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from .io import load_clip
from .jointmap import SourceMap, TargetMap, load_target_map, resolve_source_map
from .mjcf import KinematicTree, TargetPrep, prepare_tree
from .options import PRIORITY_GROUPS, RunOptions
from .resources import sample_path, skeleton_path
from .skeleton import Motion
from .stages import (
    RunContext,
    RunOutput,
    RunState,
    Stage,
    balance,
    coherence,
    contacts,
    goals,
    pelvis,
    report,
    solve,
    source,
)

__all__ = [
    "PRIORITY_GROUPS",
    "STAGES",
    "LoadedTarget",
    "RunOptions",
    "RunOutput",
    "load_target",
    "retarget_clip",
    "retarget_motion",
    "run_stages",
]

FOOT_ROLES = source.FOOT_ROLES

#: The stages of a run, in order.
STAGES: tuple[Stage, ...] = (
    source.drop_reference_frame,  # a leading T-pose is a reference, not motion
    source.scale_to_target,  # limb lengths of the source scaled to the target's
    source.transfer_pose,  # rest-pose alignment and rotation transfer: every frame's start
    contacts.find_target_feet,  # the target's foot bodies, soles and footprints
    contacts.detect_contacts,  # foot contacts of the scaled source (flat feet: raised to the soles)
    contacts.plan_support,  # the base of every frame, where planted feet stay
    contacts.roll_planted_feet,  # (options.roll_planted_feet) planted feet roll over toe and heel as the source's do
    goals.set_goals,  # effectors, goals and bases: the clip's IKProblem
    solve.solve_clip,  # CCD of the whole clip
    coherence.ease_take_offs,  # (flat feet) the pelvis base eased into flight at take-offs
    coherence.ease_pelvis_conflicts,  # frames where planted feet forbid the pelvis goal, eased
    coherence.resolve_outliers,  # isolated bad frames, from their neighbour's solution
    balance.keep_balance,  # (options.balance) the centre of mass over the support polygon
    coherence.limit_joint_steps,  # joint jumps spread over frames
    balance.keep_dynamic_balance,  # (options.dynamic_balance) the zero-moment point over the support
    pelvis.smooth_pelvis,  # the pelvis held on a smooth path within the legs' reach, the legs solved from it
)


def run_stages(run: RunContext, state: RunState, stages: tuple[Stage, ...] = STAGES) -> RunState:
    """`state` passed through each of `stages` in order."""
    for stage in stages:
        state = stage(run, state)
    return state


def retarget_motion(
    motion: Motion,
    source_map: SourceMap,
    tree: KinematicTree,
    target_map: TargetMap,
    model: mujoco.MjModel,
    options: RunOptions = RunOptions(),
    source_path: str = "",
    initial_qpos: Callable[[Motion], np.ndarray] | None = None,
) -> RunOutput:
    """Retarget an in-memory clip through `STAGES`.

    initial_qpos: maps the scaled clip to the (F, nq) initial guess instead of the rotation
    transfer (a skeleton cleaned on itself has an exact one, `selfmodel.motion_to_qpos`).
    """
    started = time.perf_counter()
    run = RunContext(
        source_map=source_map,
        tree=tree,
        target_map=target_map,
        model=model,
        options=options,
        source_path=source_path,
        initial_qpos=initial_qpos,
    )
    return report.report(run, run_stages(run, RunState(motion=motion)), started)


@dataclass(frozen=True, eq=False)
class LoadedTarget:
    """A target model as a run uses it: compiled and prepared once (`load_target`).

    model: the prepared `MjModel` (free joint added, turned upright); prep: what loading did;
    tree: its `KinematicTree`; target_map: roles, effectors and solver hints (map file applied).
    """

    model: mujoco.MjModel
    prep: TargetPrep
    tree: KinematicTree
    target_map: TargetMap


def load_target(target: str | Path, up: str | None = None, map_path: str | Path | None = None) -> LoadedTarget:
    """Compile and prepare `target` (MJCF or URDF) and read its target map (`--map` amending it)."""
    tree, prep = prepare_tree(target, up)
    return LoadedTarget(model=tree.model, prep=prep, tree=tree, target_map=load_target_map(tree, map_path, tree.model))


def retarget_clip(
    path: str | Path | None = None,
    options: RunOptions = RunOptions(),
    before_solve: Callable[[], object] | None = None,
    target: LoadedTarget | None = None,
) -> RunOutput:
    """Read a clip (default: the bundled sample) and retarget it onto `options.target`.

    before_solve: called once every input is read and checked, before the timed work (the CLI
    compiles the solver there, so a bad input fails at once and compile time is not counted).
    target: `options.target` already loaded (`load_target`; a batch worker keeps one per model).
    """
    path = Path(path) if path is not None else sample_path()
    reader = {k: v for k, v in (("scale", options.scale), ("up", options.up)) if v is not None}
    if options.topic is not None and path.suffix.lower() == ".mcap":
        reader["topic"] = options.topic
    clip = load_clip(path, **reader)
    if target is None:
        target = load_target(options.target or skeleton_path(), options.target_up, options.map_path)
    source_map = resolve_source_map(clip.motion, options.map_path)
    if before_solve is not None:
        before_solve()
    out = retarget_motion(clip.motion, source_map, target.tree, target.target_map, target.model, options, str(path))
    # What loading did to the model (free joint added, turned upright) travels with the result:
    # `validate` loads the model the same way.
    summary = replace(out.summary, target=target.prep)
    info = {**out.result.info, "target_prep": target.prep.describe(), "summary": summary.to_dict()}
    return replace(out, result=replace(out.result, info=info), summary=summary)
