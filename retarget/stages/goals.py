"""The IK problem of a run: effectors and their per-frame goals, the base of every frame, and the
solver's hints from the target sidecar.

Swing feet stay above the floor by at least SWING_CLEARANCE_M and the source's clearance;
landings and take-offs ease with no horizontal speed at the floor; take-offs roll over the toe.
Default priority (paper 9.1): support foot (the base) > swing foot > pelvis > head > hands.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..effectors import LIMBS, REACH_MARGIN, build_effectors, clamp_reach, effector_targets, limb_reach
from ..ik import IKProblem, SolverOptions
from ..jointmap import TargetMap
from ..mjcf import KinematicTree
from ..options import RunOptions
from ..pelvis_path import sole_edge
from ..planting import place_bases, seat_planted_feet, steady_toes
from .state import RunContext, RunState, ready

#: Off its plants a swing foot's lowest point stays at least this high [m]: above the 5 mm
#: within which the foot measure counts it touching, below the 1 cm a foot may hover while the
#: source's foot is on its floor (`validation.foot_geometry`).
SWING_CLEARANCE_M = 0.0075


def solver_hints(tree: KinematicTree, target_map: TargetMap, options: RunOptions) -> SolverOptions:
    """Reach windows and comfort regions from the target sidecar's [solver.joints] table.

    `reach_deg` becomes a solver reach window (paper 10: the joint stops there and passes the
    motion on; knees never lock straight, elbows stay relaxed); `comfort_m` a comfort region
    (paper 11: the joint rests while its effectors are within that distance).
    """
    joints = dict(target_map.solver.get("joints", {})) if target_map.solver else {}
    windows: dict[str, tuple[float, float]] = {}
    for name, spec in joints.items():
        if "reach_deg" in spec and options.reach_windows:
            lo, hi = (float(v) for v in np.radians(spec["reach_deg"]))
            windows[name] = (lo, hi)
    comfort = {
        name: float(spec["comfort_m"])
        for name, spec in joints.items()
        if "comfort_m" in spec and options.comfort_regions
    }
    return replace(options.solver, reach_windows=windows, comfort_regions=comfort)


def leg_tops(tree: KinematicTree, target_map: TargetMap) -> list[int]:
    """The hip bodies (left, right): the tops of the legs."""
    return [tree.body(target_map.roles[r]) for r in ("left_hip", "right_hip")]


def set_goals(run: RunContext, state: RunState) -> RunState:
    """The clip's `IKProblem`: effector goals (`effector_targets`), limb goals pulled within
    reach, the base of every frame (a planted foot at its planted pose, else the pelvis at its
    transferred pose) and the transfer with its base placed as every frame's start (with flat
    feet, the legs first seated toward plants an ankle cannot level, and toes held still under
    planted feet: `planting.seat_planted_feet`, `planting.steady_toes`)."""
    options, tree, target_map = run.options, run.tree, run.target_map
    src, pose = ready(state.scaled, "scaled").motion, ready(state.source, "source")
    feet, plan = ready(state.feet, "feet"), ready(state.plan, "plan")
    foot_bodies, frames = list(feet.bodies), src.num_frames
    # A swing foot keeps at least the source's clearance above its floor, and never brushes it.
    swing_clearance = (
        np.maximum(ready(state.contacts, "contacts").source_feet.clearance_m, SWING_CLEARANCE_M)
        if options.flat_feet
        else None
    )
    # Take-offs roll over the sole's toe edge (`planting.blend_toward_planted`).
    toe_points = [sole_edge(feet.soles[k], feet.rest_quat[k], 1.0) for k in range(2)] if options.flat_feet else None
    effectors = build_effectors(tree, target_map, options)
    target_pos, target_quat, active = effector_targets(
        effectors,
        src,
        pose.positions,
        pose.body_pos,
        pose.body_quat,
        plan,
        run.source_map,
        tree,
        target_map,
        list(pose.ankles),
        foot_bodies,
        max(1, int(round(options.blend_s * src.fps))),
        list(feet.soles),
        swing_clearance,
        toe_points,
    )

    pelvis_body = tree.body(target_map.roles["pelvis"])
    base_body = np.full(frames, pelvis_body)
    base_pos, base_quat = pose.body_pos[:, pelvis_body].copy(), pose.body_quat[:, pelvis_body].copy()
    for k in range(2):
        on = plan.base_foot == k
        base_body[on] = foot_bodies[k]
        base_pos[on], base_quat[on] = plan.planted_pos[on, k], plan.planted_quat[on, k]
    hints = solver_hints(tree, target_map, options)
    seated = pose.qpos
    if ready(state.contacts, "contacts").flat_feet:
        if not feet.can_level:  # the legs bent toward their reachable plants (`planting.seat_planted_feet`)
            seated = seat_planted_feet(tree, seated, pelvis_body, foot_bodies, leg_tops(tree, target_map), plan, hints)
        seated = steady_toes(tree, seated, foot_bodies, plan)
    qpos_init = place_bases(tree, seated, base_body, base_pos, base_quat, np.arange(frames))

    names = [e.name for e in effectors]
    windows = dict(hints.reach_windows)
    for name, roles in LIMBS:
        if name in names and all(r in target_map.roles for r in roles):
            # A goal beyond what the limb reaches without straightening past its window would
            # leave CCD wandering between arm poses from frame to frame; pull it within reach.
            k = names.index(name)
            anchor = pose.body_pos[:, tree.body(target_map.roles[roles[0]])]
            reach = limb_reach(tree, target_map, roles, windows)
            if effectors[k].body == target_map.roles[roles[2]]:  # a point beyond the end body (a palm site)
                reach += float(np.linalg.norm(effectors[k].point))
            target_pos[:, k] = clamp_reach(target_pos[:, k], anchor, REACH_MARGIN * reach)
    problem = IKProblem(
        tree=tree,
        effectors=tuple(effectors),
        target_pos=target_pos,
        target_quat=target_quat,
        active=active,
        base_body=base_body,
        base_pos=base_pos,
        base_quat=base_quat,
        qpos_init=qpos_init,
        options=hints,
    )
    return replace(state, problem=problem)
