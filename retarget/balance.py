"""Balance (paper: "keeping balance"): the centre of mass over the support polygon in stance.

The support polygon of a frame is the convex hull of the planted feet's footprints (the corners
of their geoms' bounding boxes, projected on the floor). The margin is the signed distance of
the centre of mass's ground projection to the polygon's edge: positive inside [m]. With the
balance goal on, stance frames whose margin falls below BALANCE_MARGIN_M get their pelvis goal
shifted horizontally toward the polygon and are solved again.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import ConvexHull, QhullError

from .coherence import HUNG_FROM_TRUNK, replace_frames
from .conventions import quat_to_matrix
from .ik import SolverOptions, solve
from .mjcf import KinematicTree, forward_kinematics
from .planting import SupportPlan

#: Wanted distance of the centre of mass inside the support polygon's edge [m].
BALANCE_MARGIN_M = 0.02


def centre_of_mass(tree: KinematicTree, xpos: np.ndarray, xquat: np.ndarray) -> np.ndarray:
    """(F, 3) world centre of mass [m] from body poses (F, B, 3), (F, B, 4)."""
    mass = tree.body_mass
    world_ipos = xpos + np.einsum("fbij,bj->fbi", quat_to_matrix(xquat), tree.body_ipos)
    return np.einsum("b,fbi->fi", mass, world_ipos) / max(float(mass.sum()), 1e-12)


def support_margins(plan: SupportPlan, outlines: list[np.ndarray], com_xy: np.ndarray) -> np.ndarray:
    """(F,) signed distance [m] of the CoM projection (F, 2) to the support polygon; NaN in flight."""
    frames = com_xy.shape[0]
    margin = np.full(frames, np.nan)
    rotations = quat_to_matrix(np.nan_to_num(plan.planted_quat, nan=0.0) + np.array([1e-12, 0, 0, 0]))
    # A plant keeps its pose for many frames: each distinct support (planted feet and their
    # poses) gets its hull once.
    hulls: dict[bytes, np.ndarray | None] = {}
    for f in range(frames):
        key = plan.planted_pos[f].tobytes() + rotations[f].tobytes()
        if key not in hulls:
            points = [plan.planted_pos[f, k, :2] + (outlines[k] @ rotations[f, k].T)[:, :2]
                      for k in range(2) if np.isfinite(plan.planted_pos[f, k, 0])]
            equations = None
            if points:
                try:
                    equations = ConvexHull(np.concatenate(points)).equations
                except QhullError:  # degenerate footprint (a line): no area to stand on
                    pass
            hulls[key] = equations
        equations = hulls[key]
        if equations is not None:
            margin[f] = -float(np.max(equations[:, :2] @ com_xy[f] + equations[:, 2]))
    return margin


def balance_shift(plan: SupportPlan, outlines: list[np.ndarray], com_xy: np.ndarray,
                  margin: np.ndarray) -> np.ndarray:
    """(F, 2) horizontal pelvis-goal shifts [m] that bring each short-margin stance frame's CoM
    BALANCE_MARGIN_M inside, toward the middle of the planted feet."""
    shift = np.zeros((com_xy.shape[0], 2))
    short = np.isfinite(margin) & (margin < BALANCE_MARGIN_M)
    for f in np.flatnonzero(short):
        feet = [plan.planted_pos[f, k, :2] for k in range(2) if np.isfinite(plan.planted_pos[f, k, 0])]
        toward = np.mean(feet, axis=0) - com_xy[f]
        length = np.linalg.norm(toward)
        if length > 1e-9:
            shift[f] = toward / length * min(length, BALANCE_MARGIN_M - margin[f])
    return shift


#: Time scale [s] over which balance shifts of the pelvis goal are smoothed.
BALANCE_SMOOTHING_S = 0.1


def keep_balance(tree: KinematicTree, effectors, target_pos: np.ndarray, target_quat: np.ndarray,
                 active: np.ndarray, base_body: np.ndarray, qpos_init: np.ndarray, hints: SolverOptions, solved,
                 plan, outlines: list[np.ndarray], fps: float, rounds: int = 2):
    """The balance goal: shift the pelvis goal of stance frames whose centre of mass leaves the
    support polygon (see `retarget.balance`) and solve them again. Returns the result and the
    goals it was solved for."""
    names = [e.name for e in effectors]
    pelvis = names.index("pelvis")
    goals = target_pos.copy()
    for _ in range(rounds):
        xpos, xquat = forward_kinematics(tree, solved.qpos)
        com = centre_of_mass(tree, xpos, xquat)[:, :2]
        shift = balance_shift(plan, outlines, com, support_margins(plan, outlines, com))
        # Smoothed over time: a shift that switches on in one frame would make the body jump.
        shift = gaussian_filter1d(shift, BALANCE_SMOOTHING_S * fps, axis=0, mode="nearest")
        frames = np.flatnonzero((np.abs(shift).max(axis=1) > 1e-4) & active[:, pelvis])
        if frames.size == 0:
            break
        # Head and hands hang from the trunk: they move with the pelvis goal, or they would
        # pull the trunk (and through it the support leg) back.
        for k in [pelvis] + [names.index(n) for n in HUNG_FROM_TRUNK if n in names]:
            goals[frames, k, :2] += shift[frames]
        again = solve(tree, effectors, goals[frames], target_quat[frames], active[frames], base_body[frames],
                      qpos_init[frames], hints)
        solved = replace_frames(solved, frames, again)
    return solved, goals


def balance_summary(margin: np.ndarray, goal: bool) -> dict:
    """Share of stance frames whose centre of mass is over the support polygon, and the worst margin."""
    stance = np.isfinite(margin)
    return {
        "goal": goal,
        "stance_frames": int(stance.sum()),
        "com_inside_fraction": round(float(np.mean(margin[stance] >= 0.0)), 4) if stance.any() else 1.0,
        "min_margin_mm": round(float(margin[stance].min()) * 1e3, 1) if stance.any() else 0.0,
    }
