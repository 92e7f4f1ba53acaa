"""The balance goals. Static (`options.balance`; paper: "keeping balance"): stance frames whose
centre of mass leaves the support polygon get their pelvis goal shifted toward it and are solved
again (`retarget.balance` measures the margin). Dynamic (`options.dynamic_balance`, after the
joint-step limit): the pelvis goal shifted so that the zero-moment point of the centre of mass stays over
the support (`balance.zmp_correction`), the legs solved again."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..balance import balance_shift, centre_of_mass, support_hulls, support_margins, zmp_correction
from ..mjcf import forward_kinematics
from .coherence import HUNG_FROM_TRUNK, replace_frames
from .state import RunContext, RunState, ready

#: Time scale [s] over which balance shifts of the pelvis goal are smoothed.
BALANCE_SMOOTHING_S = 0.1
BALANCE_ROUNDS = 2
#: Rounds of the dynamic balance goal: the body's centre of mass does not follow the pelvis 1:1.
DYNAMIC_BALANCE_ROUNDS = 6


def keep_balance(run: RunContext, state: RunState) -> RunState:
    """With the balance goal on, shift the pelvis goal (and the goals hung from the trunk) of
    stance frames whose centre of mass leaves the support polygon and solve them again; the
    shifted goals are kept by the later passes (`RunState.goals`)."""
    if not run.options.balance:
        return state
    problem, solved, plan = state.current_problem(), ready(state.solved, "solved"), ready(state.plan, "plan")
    outlines = list(ready(state.feet, "feet").outlines)
    names = problem.effector_names
    pelvis = names.index("pelvis")
    goals = problem.target_pos.copy()
    for _ in range(BALANCE_ROUNDS):
        xpos, xquat = forward_kinematics(run.tree, solved.qpos)
        com = centre_of_mass(run.tree, xpos, xquat)[:, :2]
        shift = balance_shift(plan, outlines, com, support_margins(plan, outlines, com))
        # Smoothed over time: a shift that switches on in one frame would make the body jump.
        shift = gaussian_filter1d(shift, BALANCE_SMOOTHING_S * state.fps, axis=0, mode="nearest")
        frames = np.flatnonzero((np.abs(shift).max(axis=1) > 1e-4) & problem.active[:, pelvis])
        if frames.size == 0:
            break
        # Head and hands hang from the trunk: they move with the pelvis goal, or they would
        # pull the trunk (and through it the support leg) back.
        for k in [pelvis] + [names.index(n) for n in HUNG_FROM_TRUNK if n in names]:
            goals[frames, k, :2] += shift[frames]
        again = problem.with_goals(goals).frames(frames).solve()
        solved = replace_frames(solved, frames, again)
    return replace(state, solved=solved, goals=goals)


def keep_dynamic_balance(run: RunContext, state: RunState) -> RunState:
    """With the dynamic balance goal on (`options.dynamic_balance`), shift the pelvis goal by
    the correction that brings the zero-moment point of the solved centre of mass inside the
    planted feet's support polygon (`balance.zmp_correction`) and solve the legs of those frames
    again, in rounds (the body's centre of mass does not follow the pelvis 1:1)."""
    if not run.options.dynamic_balance:
        return state
    problem, solved, plan = state.current_problem(), ready(state.solved, "solved"), ready(state.plan, "plan")
    index, polygons = support_hulls(plan, list(ready(state.feet, "feet").outlines))
    names = problem.effector_names
    pelvis = names.index("pelvis")
    # Only the legs are solved again, from the motion they correct (the joint-step limit has
    # run): a small goal shift moves them a little, on the same branch, and the trunk, head and
    # arms ride on the pelvis as they are. A fresh solve from the rotation transfer (or the step
    # limit run again) jitters the centre of mass by about 5 mm from frame to frame, which is
    # 0.2 m of ZMP at 30 fps (the 5-sample cubic second derivative amplifies it 480 times, times
    # h / g); solving the arms again brings back the jumps the step limit removed. The step limit
    # is not run again (it re-solves every frame and brings the jitter back); the legs' own
    # steps are not bounded, so a few leg joints jump (the summary's joint_jumps counts them).
    active = problem.active.copy()
    active[:, [names.index(n) for n in HUNG_FROM_TRUNK if n in names]] = False
    goals = problem.target_pos.copy()
    for _ in range(DYNAMIC_BALANCE_ROUNDS):
        xpos, xquat = forward_kinematics(run.tree, solved.qpos)
        shift = zmp_correction(centre_of_mass(run.tree, xpos, xquat), state.fps, index, polygons)
        frames = np.flatnonzero((np.abs(shift).max(axis=1) > 1e-4) & problem.active[:, pelvis])
        if frames.size == 0:
            break
        goals[frames, pelvis, :2] += shift[frames]
        legs = replace(problem.with_goals(goals), active=active, qpos_init=np.asarray(solved.qpos))
        solved = replace_frames(solved, frames, legs.frames(frames).solve())
    return replace(state, solved=solved, goals=goals)
