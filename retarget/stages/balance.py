"""The balance goal (`options.balance`; paper: "keeping balance"): stance frames whose centre of
mass leaves the support polygon get their pelvis goal shifted toward it and are solved again
(`retarget.balance` measures the margin)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from ..balance import balance_shift, centre_of_mass, support_hulls, support_margins, zmp_correction
from ..mjcf import forward_kinematics
from .coherence import HUNG_FROM_TRUNK, limit_joint_steps, replace_frames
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
    """With the dynamic balance goal on (`options.dynamic_balance`), shift the pelvis goal (and
    the goals hung from the trunk) by the correction that brings the zero-moment point of the
    solved centre of mass inside the planted feet's support polygon (`balance.zmp_correction`)
    and solve those frames again; the shifted goals are kept by the later passes."""
    if not run.options.dynamic_balance:
        return state
    problem, solved, plan = state.current_problem(), ready(state.solved, "solved"), ready(state.plan, "plan")
    index, polygons = support_hulls(plan, list(ready(state.feet, "feet").outlines))
    names = problem.effector_names
    pelvis = names.index("pelvis")
    moved = [pelvis] + [names.index(n) for n in HUNG_FROM_TRUNK if n in names]
    goals = problem.target_pos.copy()
    for _ in range(DYNAMIC_BALANCE_ROUNDS):
        xpos, xquat = forward_kinematics(run.tree, solved.qpos)
        shift = zmp_correction(centre_of_mass(run.tree, xpos, xquat), state.fps, index, polygons)
        frames = np.flatnonzero((np.abs(shift).max(axis=1) > 1e-4) & problem.active[:, pelvis])
        if frames.size == 0:
            break
        for k in moved:
            goals[frames, k, :2] += shift[frames]
        again = problem.with_goals(goals).frames(frames).solve()
        # The joint-step limit that follows spreads the re-solved frames' jumps over their
        # neighbours, which moves the centre of mass: each round measures the motion after it.
        state = limit_joint_steps(run, replace(state, solved=replace_frames(solved, frames, again), goals=goals))
        solved = ready(state.solved, "solved")
    return replace(state, solved=solved, goals=goals)
