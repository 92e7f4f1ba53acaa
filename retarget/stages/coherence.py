"""Temporal coherence of a solved clip: the base eased at take-offs, frames around pelvis
conflicts solved again with eased goals, isolated bad frames solved again from their
neighbour, joint jumps spread over frames.

Each pass solves sub-problems (`IKProblem.frames`) of the run's problem, with the goals the
later passes keep (`RunState.current_problem`), and takes what it solved into the result.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import binary_dilation, gaussian_filter1d

from .. import planting
from ..coherence import joint_step_allowance, leg_bodies
from ..ik import IKResult
from ..mjcf import forward_kinematics as tree_fk
from ..mjcf import scalar_joint_columns
from .state import RunContext, RunState, ready

#: Where the pelvis misses its goal by more than this [m] (the planted feet forbid it), the
#: pelvis goals around it are replaced by the smoothed path it did reach, and re-solved, so the
#: legs do not jump when the conflict ends (a base switch, a take-off).
PELVIS_CONFLICT_M = 0.01
#: Effectors whose goals move with an eased or shifted pelvis goal.
HUNG_FROM_TRUNK = ("head", "left_hand", "right_hand")
#: The feet's effectors (swing goal and plant, `effectors.build_effectors`).
FOOT_EFFECTORS = tuple(f"{side}_foot{end}" for side in ("left", "right") for end in ("", "_planted"))
CONFLICT_WINDOW_S = 0.15
CONFLICT_SMOOTHING_S = 0.04

#: A frame whose worst error exceeds both this [m] and OUTLIER_RATIO times its neighbours' is
#: solved again from the previous frame's solution (a poor start from the transfer).
OUTLIER_ERROR_M = 0.005
OUTLIER_RATIO = 2.0
OUTLIER_ROUNDS = 2


def replace_frames(solved: IKResult, frames: np.ndarray, again: IKResult) -> IKResult:
    """`solved` with the given frames taken from `again`, solved for those frames."""
    fields = {}
    for name in IKResult._fields:
        values = np.array(getattr(solved, name))
        values[frames] = getattr(again, name)
        fields[name] = values
    return solved._replace(**fields)


def ease_take_offs(run: RunContext, state: RunState) -> RunState:
    """With flat feet, the pelvis base of the first frames of flight eased from where the
    stance solve left the pelvis position (`planting.ease_flight_bases`), and those frames
    solved again: the base does not jump at a take-off, so the step limit does not push the
    feet into the floor."""
    if not run.options.flat_feet:
        return state
    tree, problem, solved = run.tree, ready(state.problem, "problem"), ready(state.solved, "solved")
    pose = ready(state.source, "source")
    pelvis = tree.body(run.target_map.roles["pelvis"])
    blend_frames = max(1, int(round(run.options.blend_s * state.fps)))
    base_pos, base_quat, eased = planting.ease_flight_bases(
        tree,
        pelvis,
        problem.base_body,
        problem.base_pos,
        problem.base_quat,
        pose.body_pos[:, pelvis],
        solved.qpos,
        blend_frames,
    )
    if not eased.size:
        return state
    qpos_init = planting.place_bases(tree, problem.qpos_init, problem.base_body, base_pos, base_quat, eased)
    state = replace(state, problem=replace(problem, base_pos=base_pos, base_quat=base_quat, qpos_init=qpos_init))
    again = state.current_problem().frames(eased).solve()
    return replace(state, solved=replace_frames(solved, eased, again))


def ease_pelvis_conflicts(run: RunContext, state: RunState) -> RunState:
    """Re-solve the frames around pelvis conflicts with eased pelvis goals (see above); the eased
    goals are used for those frames only."""
    problem, solved = state.current_problem(), ready(state.solved, "solved")
    names = problem.effector_names
    if "pelvis" not in names:
        return state
    k = names.index("pelvis")
    conflict = problem.active[:, k] & (solved.error_m[:, k] > PELVIS_CONFLICT_M)
    if not conflict.any():
        return state
    fps = state.fps
    window = binary_dilation(conflict, iterations=max(1, int(round(CONFLICT_WINDOW_S * fps))))
    reached, _ = tree_fk(problem.tree, solved.qpos)
    pelvis_body = problem.tree.body(problem.effectors[k].body)
    path = gaussian_filter1d(reached[:, pelvis_body], CONFLICT_SMOOTHING_S * fps, axis=0, mode="nearest")
    eased = problem.target_pos.copy()
    eased[window, k] = path[window]
    # Head and hands hang from the trunk: they move with the eased pelvis goal, or their goals
    # (now at the head top and the palms, far from the trunk's joints) pull the trunk back to
    # where the planted feet forbid it and the body jumps at the base switch.
    for name in HUNG_FROM_TRUNK:
        if name in names:
            eased[window, names.index(name)] += path[window] - problem.target_pos[window, k]
    frames = np.flatnonzero(window)
    again = problem.with_goals(eased).frames(frames).solve()
    return replace(state, solved=replace_frames(solved, frames, again))


def resolve_outliers(run: RunContext, state: RunState) -> RunState:
    """Re-solve isolated bad frames from their predecessor's solution; keep what is better.

    Every frame starts from its own rotation transfer, which is coherent but now and then lands
    the CCD in a poor minimum for one frame; its neighbour's solution is a start close to the
    answer.
    """
    problem, solved = state.current_problem(), ready(state.solved, "solved")
    qpos, error = solved.qpos.copy(), solved.error_m.copy()
    oerr, iters, success = solved.orientation_error_rad.copy(), solved.iterations.copy(), solved.success.copy()
    for _ in range(OUTLIER_ROUNDS):
        worst = error.max(axis=1)
        around = np.maximum(np.r_[worst[1:2], worst[:-1]], np.r_[worst[1:], worst[-2:-1]])
        bad = np.flatnonzero((worst > OUTLIER_ERROR_M) & (worst > OUTLIER_RATIO * around))
        bad = bad[bad > 0]
        if bad.size == 0:
            break
        sub = problem.frames(bad)
        start = planting.place_bases(
            problem.tree, qpos[bad - 1], sub.base_body, sub.base_pos, sub.base_quat, np.arange(bad.size)
        )
        again = replace(sub, qpos_init=start).solve()
        better = again.error_m.max(axis=1) < worst[bad]
        keep = bad[better]
        qpos[keep], error[keep] = again.qpos[better], again.error_m[better]
        oerr[keep], success[keep] = again.orientation_error_rad[better], again.success[better]
        iters[keep] = iters[keep] + again.iterations[better]
    return replace(
        state,
        solved=solved._replace(qpos=qpos, error_m=error, orientation_error_rad=oerr, iterations=iters, success=success),
    )


def limit_joint_steps(run: RunContext, state: RunState) -> RunState:
    """Spread joint jumps over frames (`IKProblem.solve_step_limited` with `joint_step_allowance`
    of the source's own steps).

    A jump is CCD changing branch between two frames (a base switch, a goal leaving or entering
    reach, a redundant arm turning the other way); re-solving with every joint bounded near the
    previous frame lets the priorities decide what gives way for those frames. The feet come
    before smooth joints: where the bounds would push a foot off its goal (a swing leg turning
    fast at a 30 fps take-off), the joints that move it are freed, and if that is not enough
    they keep the frame's own pose: a leg may jump, the trunk and arms never.
    """
    problem = state.current_problem()
    kept = np.array([name in FOOT_EFFECTORS for name in problem.effector_names], dtype=bool)
    limited, _ = problem.solve_step_limited(ready(state.solved, "solved"), step_allowance(run, state), kept)
    return replace(state, solved=limited)


def step_allowance(run: RunContext, state: RunState) -> np.ndarray:
    """(F-1, C) the largest step of each hinge/slide column from frame to frame
    (`coherence.joint_step_allowance` of the source's own steps; upper body: off the legs)."""
    tree = run.tree
    _, joints = scalar_joint_columns(tree)
    legs = leg_bodies(tree, list(ready(state.feet, "feet").bodies))
    upper = np.array([int(tree.jnt_body[j]) not in legs for j in joints], dtype=bool)
    return joint_step_allowance(ready(state.source, "source").steps, state.fps, upper)
