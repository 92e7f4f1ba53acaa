"""The geometry of a smooth pelvis path within the legs' reach (`stages.pelvis.smooth_pelvis`).

`pelvis_drop`: how far the pelvis must go down for its hips to reach their held ankles, smooth
in time and never less than needed (`needed_drop`, `covering_smooth`). `smooth_offsets`,
`smooth_quats`: where the solve put the pelvis, its scatter from frame to frame smoothed out.
`sole_edge`: the toe and heel edges a planted foot pivots about.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .conventions import quat_to_matrix
from .effectors import FootSole

#: The offset of the reached pelvis from its goal is smoothed with a Gaussian of this standard
#: deviation [s]: it passes the 1-2 Hz of a walk's pelvis bob (about 0.9 of the amplitude at
#: 2 Hz) and removes the frame-to-frame scatter of the solver's compromises (a few frames).
PATH_SMOOTHING_S = 0.04
#: The drop that brings the hips within reach is held at its largest over +- this long [s] and
#: smoothed over the same span (`covering_smooth`): a change of 10 cm then takes about 0.3 s
#: and accelerates the pelvis by at most about 5 m/s^2, what a walk's pelvis bob does.
DROP_WINDOW_S = 0.2


def smooth_offsets(reached: np.ndarray, goal: np.ndarray, fps: float, sigma_s: float = PATH_SMOOTHING_S) -> np.ndarray:
    """(F, 3) `goal` plus the Gaussian-smoothed (`sigma_s` [s] at `fps`) offset of `reached` from it.

    reached, goal: (F, 3) world [m]. The goal's own motion is kept as it is; only the offset is
    smoothed (the ends held, `mode="nearest"`).
    """
    reached, goal = np.asarray(reached, float), np.asarray(goal, float)
    if len(goal) < 2 or sigma_s * fps <= 0:
        return reached.copy()
    return goal + gaussian_filter1d(reached - goal, sigma_s * fps, axis=0, mode="nearest")


def smooth_quats(quat: np.ndarray, fps: float, sigma_s: float = PATH_SMOOTHING_S) -> np.ndarray:
    """(F, 4) unit (w, x, y, z) quaternions `quat` (F, 4) smoothed with a Gaussian of `sigma_s` [s]:
    signs made consistent from frame to frame, the components smoothed, the result normalised
    (for rotations a few degrees apart within the window this is their weighted mean)."""
    q = np.array(quat, float)
    if len(q) < 2 or sigma_s * fps <= 0:
        return q
    flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0, -1.0, 1.0))
    q[1:] *= flip[:, None]
    q = gaussian_filter1d(q, sigma_s * fps, axis=0, mode="nearest")
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def needed_drop(hips: np.ndarray, ankles: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """(F,) smallest downward shift of the pelvis [m] that puts every hip within reach of its ankle.

    hips: (F, L, 3) world position of each leg's hip [m]; ankles: (F, L, 3) world position of
    each leg's planted ankle, NaN rows where the foot is not planted [m]; reach: (L,) farthest
    hip-to-ankle distance of each leg [m].

    Lowering the hip by d keeps its horizontal distance r to the ankle and shortens its height
    v above the ankle to v - d; it is within reach R once (v - d)^2 + r^2 <= R^2, that is for
    d >= v - sqrt(R^2 - r^2). An ankle farther than R horizontally cannot be reached by lowering;
    its hip is brought down to the ankle's height (d = v), the closest lowering gets. A hip within
    reach, or below its ankle, needs 0.
    """
    hips, ankles, reach = np.asarray(hips, float), np.asarray(ankles, float), np.asarray(reach, float)
    offset = hips - ankles
    horizontal_sq = offset[..., 0] ** 2 + offset[..., 1] ** 2
    within = np.sqrt(np.maximum(reach**2 - horizontal_sq, 0.0))
    need = np.clip(offset[..., 2] - within, 0.0, None)
    need = np.where(np.isfinite(need), need, 0.0)
    return need.max(axis=1) if need.ndim == 2 and need.shape[1] else np.zeros(len(hips))


def covering_smooth(values: np.ndarray, half: int) -> np.ndarray:
    """(F,) a smooth curve never below `values` (F,): the running maximum over +-`half` frames,
    smoothed by a Gaussian of standard deviation half / 3 cut off at +-`half` frames.

    Every frame's result is a weighted mean of maxima whose windows all contain that frame, so it
    is at least its value. A step of height D comes out as a Gaussian's integral, whose second
    difference peaks at about 0.24 D / (half / 3)^2 per frame^2: no kink (a box mean would leave
    two, each a jump of the slope). The ends repeat the first and last frames.
    """
    values = np.asarray(values, float)
    half = max(int(half), 0)
    if half == 0 or values.size == 0:
        return values.copy()
    padded = np.pad(values, half, mode="edge")
    peaks = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(axis=1)
    return np.maximum(gaussian_filter1d(peaks, half / 3.0, mode="nearest", radius=half), values)


def half_window(seconds: float, fps: float) -> int:
    """`seconds` at `fps` in whole frames (at least 1)."""
    return max(1, int(round(seconds * fps)))


def pelvis_drop(hips: np.ndarray, ankles: np.ndarray, reach: np.ndarray, fps: float) -> np.ndarray:
    """(F,) the drop [m] that brings the hips within reach of their planted ankles (`needed_drop`),
    made smooth by `covering_smooth` over DROP_WINDOW_S at `fps`, never less than needed."""
    return covering_smooth(needed_drop(hips, ankles, reach), half_window(DROP_WINDOW_S, fps))


#: Pivot modes of a held foot: flat on its sole, rolling about its toe edge, about its heel edge.
FLAT, TOE, HEEL = 0, 1, 2
#: Sole points this close to the foremost (rearmost) lowest point belong to its edge [m].
EDGE_DEPTH_M = 0.01


def sole_edge(sole: FootSole, rest_quat: np.ndarray, forward: float) -> np.ndarray:
    """(2, 3) body-frame points of a sole's front (`forward` = 1) or back (-1) edge: among the
    lowest points of the rest pose (within 1 mm), those within EDGE_DEPTH_M of the foremost (or
    rearmost; the rest pose faces +X), the outermost on each side, on the surface of their
    spheres. A foot held at both can only roll about that edge (take-offs roll over the front
    one, `planting.blend_toward_planted`); a sole with one such point (a single capsule) gives
    it twice."""
    rot = quat_to_matrix(np.asarray(rest_quat, float)[None])[0]
    world = sole.points @ rot.T
    bottom = world[:, 2] - sole.radii
    low = np.flatnonzero(bottom <= bottom.min() + 1e-3)
    along = forward * world[low, 0]
    edge = low[along >= along.max() - EDGE_DEPTH_M]
    ends = edge[[np.argmin(world[edge, 1]), np.argmax(world[edge, 1])]]
    down = rot.T @ np.array([0.0, 0.0, -1.0])
    return sole.points[ends] + sole.radii[ends, None] * down


def nlerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(F, 4) unit quaternions `a` (F, 4) blended toward `b` (F, 4) by `w` (F,) in [0, 1]
    (normalised linear interpolation, the shorter way)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    b = np.where(np.sum(a * b, axis=1, keepdims=True) < 0, -b, b)
    q = a + np.asarray(w, float)[:, None] * (b - a)
    return q / np.linalg.norm(q, axis=1, keepdims=True)
