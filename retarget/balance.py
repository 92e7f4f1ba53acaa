"""Balance (paper: "keeping balance"): the centre of mass over the support polygon in stance.

The support polygon of a frame is the convex hull of the planted feet's footprints (the corners
of their geoms' bounding boxes, projected on the floor). The margin is the signed distance of
the centre of mass's ground projection to the polygon's edge: positive inside [m]. With the
balance goal on, stance frames whose margin falls below BALANCE_MARGIN_M get their pelvis goal
shifted horizontally toward the polygon and are solved again (`stages.balance`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .conventions import quat_to_matrix
from .mjcf import KinematicTree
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
            points = [
                plan.planted_pos[f, k, :2] + (outlines[k] @ rotations[f, k].T)[:, :2]
                for k in range(2)
                if np.isfinite(plan.planted_pos[f, k, 0])
            ]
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


def balance_shift(plan: SupportPlan, outlines: list[np.ndarray], com_xy: np.ndarray, margin: np.ndarray) -> np.ndarray:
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
