"""Balance (paper: "keeping balance"): the centre of mass over the support polygon in stance.

The support polygon of a frame is the convex hull of the planted feet's footprints (the corners
of their geoms' bounding boxes, projected on the floor). The margin is the signed distance of
the centre of mass's ground projection to the polygon's edge: positive inside [m]. With the
balance goal on, stance frames whose margin falls below BALANCE_MARGIN_M get their pelvis goal
shifted horizontally toward the polygon and are solved again (`stages.balance`).
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from .conventions import quat_to_matrix
from .mjcf import KinematicTree
from .planting import SupportPlan

#: Wanted distance of the centre of mass inside the support polygon's edge [m].
BALANCE_MARGIN_M = 0.02


def mass_centre(xpos: np.ndarray, xmat: np.ndarray, body_ipos: np.ndarray, body_mass: np.ndarray) -> np.ndarray:
    """(F, 3) world centre of mass [m] of bodies at xpos (F, B, 3) [m] turned by xmat (F, B, 3, 3),
    each body's mass body_mass (B,) [kg] at body_ipos (B, 3) in its frame [m]."""
    world_ipos = xpos + np.einsum("fbij,bj->fbi", xmat, body_ipos)
    return np.einsum("b,fbi->fi", body_mass, world_ipos) / max(float(body_mass.sum()), 1e-12)


def centre_of_mass(tree: KinematicTree, xpos: np.ndarray, xquat: np.ndarray) -> np.ndarray:
    """(F, 3) world centre of mass [m] from body poses (F, B, 3), (F, B, 4)."""
    return mass_centre(xpos, quat_to_matrix(xquat), tree.body_ipos, tree.body_mass)


def _support_clouds(plan: SupportPlan, outlines: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The distinct supports of a clip: (F,) index of each frame's support (-1 in flight) and
    each support's footprint points, (P, 2) world [m]. A plant keeps its pose for many frames,
    so each distinct support (planted feet and their poses) is built once."""
    frames = plan.planted_pos.shape[0]
    index = np.full(frames, -1)
    rotations = quat_to_matrix(np.nan_to_num(plan.planted_quat, nan=0.0) + np.array([1e-12, 0, 0, 0]))
    keys: dict[bytes, int] = {}
    clouds: list[np.ndarray] = []
    for f in range(frames):
        key = plan.planted_pos[f].tobytes() + rotations[f].tobytes()
        if key not in keys:
            points = [
                plan.planted_pos[f, k, :2] + (outlines[k] @ rotations[f, k].T)[:, :2]
                for k in range(2)
                if np.isfinite(plan.planted_pos[f, k, 0])
            ]
            keys[key] = -1
            if points:
                keys[key] = len(clouds)
                clouds.append(np.concatenate(points))
        index[f] = keys[key]
    return index, clouds


def _hull(cloud: np.ndarray) -> ConvexHull | None:
    try:
        return ConvexHull(cloud)
    except QhullError:  # degenerate footprint (a line): no area to stand on
        return None


def support_margins(plan: SupportPlan, outlines: list[np.ndarray], com_xy: np.ndarray) -> np.ndarray:
    """(F,) signed distance [m] of the CoM projection (F, 2) to the support polygon; NaN in flight."""
    margin = np.full(com_xy.shape[0], np.nan)
    index, clouds = _support_clouds(plan, outlines)
    equations = [None if hull is None else hull.equations for hull in map(_hull, clouds)]
    for f in np.flatnonzero(index >= 0):
        eq = equations[index[f]]
        if eq is not None:
            margin[f] = -float(np.max(eq[:, :2] @ com_xy[f] + eq[:, 2]))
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


# Dynamic balance (Kajita's cart-table model, as Nakaoka et al. use it to retarget dance onto a
# humanoid): the floor's force acts at the zero-moment point p = c_xy - (h / g) c_xy'' of the
# centre of mass c (height h above the floor); a motion can be followed on its feet only while p
# stays inside the support polygon. `zmp_correction` finds a smooth horizontal shift d of the
# centre of mass that brings p + d - (h / g) d'' inside.

GRAVITY = 9.81  # [m/s^2]
#: Savitzky-Golay window [s] of the centre of mass's acceleration: the stepping check's tracker
#: follows the reference's accelerations with this smoothing (validation.toml's rollout window).
ZMP_WINDOW_S = 0.15
#: Scale of the correction [m]: the penalty on the shift's size (a ZMP miss weighs
#: (ZMP_SHIFT_SCALE_M / ZMP_TOLERANCE_M)^2 times a shift of the same length).
ZMP_SHIFT_SCALE_M = 0.1
#: Scale of the correction's speed [m/s]: its penalty keeps the shift smooth.
ZMP_SHIFT_SPEED_M_S = 0.1
#: A ZMP this far past the shrunk polygon [m] is as costly as a shift of ZMP_SHIFT_SCALE_M.
ZMP_TOLERANCE_M = 0.002


def _savgol_window(fps: float, frames: int, window_s: float) -> int:
    """Odd window [samples] of window_s at fps, at least 5 and at most the clip."""
    window = max(int(round(window_s * fps)) | 1, 5)
    return min(window, frames if frames % 2 else frames - 1)


def acceleration_operator(frames: int, fps: float, window_s: float = ZMP_WINDOW_S) -> sparse.csr_matrix:
    """(F, F) sparse: x'' [m/s^2] = A @ x [m], the cubic Savitzky-Golay second derivative over
    window_s (edges: the fit of the first / last window, scipy's mode="interp")."""
    # Imported here: scipy.signal costs about a second of start-up, which `run` without the
    # dynamic balance goal does not need.
    from scipy.signal import savgol_coeffs, savgol_filter

    if frames < 5:
        return sparse.csr_matrix((frames, frames))
    window = _savgol_window(fps, frames, window_s)
    half = window // 2
    dt = 1.0 / fps
    # Each interior row is the filter's kernel; the edge rows come from the fit of one window.
    kernel = savgol_coeffs(window, 3, deriv=2, delta=dt, use="dot")
    offsets = np.arange(-half, half + 1)
    rows = np.repeat(np.arange(half, frames - half), window)
    cols = (rows.reshape(-1, window) + offsets).ravel()
    vals = np.tile(kernel, frames - 2 * half)
    edge = savgol_filter(np.eye(window), window, 3, deriv=2, delta=dt, axis=0, mode="interp")
    top_r, top_c = np.meshgrid(np.arange(half), np.arange(window), indexing="ij")
    bottom_r, bottom_c = np.meshgrid(
        np.arange(frames - half, frames), np.arange(frames - window, frames), indexing="ij"
    )
    rows = np.concatenate([rows, top_r.ravel(), bottom_r.ravel()])
    cols = np.concatenate([cols, top_c.ravel(), bottom_c.ravel()])
    vals = np.concatenate([vals, edge[:half].ravel(), edge[window - half :].ravel()])
    return sparse.csr_matrix((vals, (rows, cols)), shape=(frames, frames))


def zero_moment_point(com: np.ndarray, fps: float, window_s: float = ZMP_WINDOW_S) -> np.ndarray:
    """(F, 2) zero-moment point [m] of the cart-table model from the centre of mass com (F, 3)
    world [m] (floor at z = 0): p = c_xy - (c_z / g) c_xy''."""
    acc = acceleration_operator(com.shape[0], fps, window_s) @ com[:, :2]
    return com[:, :2] - com[:, 2:3] / GRAVITY * acc


def support_hulls(plan: SupportPlan, outlines: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The support polygon of each frame: (F,) index into the list of distinct polygons (-1 in
    flight or when the footprint has no area), and the polygons as (K, 2) counter-clockwise
    world vertices [m]."""
    support, clouds = _support_clouds(plan, outlines)
    polygon_of = np.full(len(clouds) + 1, -1)  # the last entry maps index -1 (flight) to -1
    polygons: list[np.ndarray] = []
    for k, (cloud, hull) in enumerate(zip(clouds, map(_hull, clouds))):
        if hull is not None:
            polygon_of[k] = len(polygons)
            polygons.append(cloud[hull.vertices])
    return polygon_of[support], polygons


def shrink_polygon(vertices: np.ndarray, margin: float) -> np.ndarray:
    """(K, 2) counter-clockwise vertices of the polygon `vertices` with every edge moved `margin`
    [m] inward; the polygon itself when it is too thin for the margin."""
    edge = np.roll(vertices, -1, axis=0) - vertices
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / np.linalg.norm(edge, axis=1, keepdims=True)
    halfspaces = np.concatenate([normal, -(np.einsum("kd,kd->k", normal, vertices) - margin)[:, None]], axis=1)
    inside = vertices.mean(axis=0)
    if np.max(halfspaces[:, :2] @ inside + halfspaces[:, 2]) >= -1e-6:
        return vertices  # the centroid is within the margin of an edge: no shrunk polygon around it
    try:
        corners = HalfspaceIntersection(halfspaces, inside).intersections
        return corners[ConvexHull(corners).vertices]
    except QhullError:
        return vertices


def nearest_in_polygon(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(N, 2) the points of the convex polygon `vertices` (K, 2, counter-clockwise) nearest to
    `points` (N, 2); a point inside is its own."""
    a = vertices[None]
    edge = np.roll(vertices, -1, axis=0)[None] - a
    rel = points[:, None] - a  # (N, K, 2)
    cross = edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]
    inside = np.all(cross >= 0, axis=1)
    t = np.clip(np.einsum("nkd,nkd->nk", rel, edge) / np.einsum("nkd,nkd->nk", edge, edge), 0.0, 1.0)
    near = a + t[..., None] * edge
    best = np.argmin(np.linalg.norm(near - points[:, None], axis=2), axis=1)
    out = near[np.arange(len(points)), best]
    out[inside] = points[inside]
    return out


def zmp_correction(
    com: np.ndarray,
    fps: float,
    index: np.ndarray,
    polygons: list[np.ndarray],
    margin: float = BALANCE_MARGIN_M,
    window_s: float = ZMP_WINDOW_S,
    iterations: int = 20,
) -> np.ndarray:
    """(F, 2) horizontal shift d [m] of the centre of mass com (F, 3) world [m] that brings its
    zero-moment point p' = p + d - (h / g) d'' `margin` inside the support polygon of each frame
    with support (`support_hulls`: index, polygons); zero where nothing is to be moved.

    The least-squares problem over the whole clip: minimise |d / ZMP_SHIFT_SCALE_M|^2 +
    |d' / ZMP_SHIFT_SPEED_M_S|^2 + |dist(p', shrunk polygon) / ZMP_TOLERANCE_M|^2. The last term
    is handled by an active set: each round pulls the frames whose p' is outside toward its
    nearest point of the polygon (a sparse banded solve, both axes at once) until the set settles.
    """
    from scipy.sparse.linalg import splu

    frames = com.shape[0]
    shift = np.zeros((frames, 2))
    supported = index >= 0
    if frames < 5 or not supported.any():
        return shift
    dt = 1.0 / fps
    zmp_map = sparse.identity(frames, format="csr") - sparse.diags(com[:, 2] / GRAVITY) @ acceleration_operator(
        frames, fps, window_s
    )
    zmp = zero_moment_point(com, fps, window_s)
    shrunk = [shrink_polygon(p, margin) for p in polygons]
    velocity = sparse.diags([-np.ones(frames - 1), np.ones(frames - 1)], [0, 1], shape=(frames - 1, frames)) / dt
    regular = sparse.identity(frames) / ZMP_SHIFT_SCALE_M**2 + (velocity.T @ velocity) / ZMP_SHIFT_SPEED_M_S**2
    weight = 1.0 / ZMP_TOLERANCE_M**2
    active = np.zeros(frames, bool)
    for _ in range(iterations):
        moved = zmp + zmp_map @ shift
        target = moved.copy()
        for k, polygon in enumerate(shrunk):
            rows = np.flatnonzero(index == k)
            target[rows] = nearest_in_polygon(moved[rows], polygon)
        outside = np.linalg.norm(target - moved, axis=1) > 1e-9
        now = active | outside
        if np.array_equal(now, active) and not outside.any():
            break
        active = now
        # A frame once active keeps pulling toward its nearest point (itself once inside):
        # frames do not flip in and out of the set.
        select = sparse.diags(active.astype(float) * weight)
        system = (regular + zmp_map.T @ select @ zmp_map).tocsc()
        shift = splu(system).solve(zmp_map.T @ (select @ (target - zmp)))
    return shift
