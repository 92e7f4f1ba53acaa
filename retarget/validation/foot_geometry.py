"""Foot contact quality measured from geometry alone: touching, skid, penetration, sole tilt.

The definition (issue 13), applied to a result's `qpos` on its MuJoCo model with no contact
labels:

- Every collision geom of a foot (the foot body's subtree) is *touching* in a frame when its
  nearest point to the floor plane is within TOUCH_M = 5 mm of it (`mj_geomDistance`; below the
  plane counts, its depth is the penetration). A foot touches when one of its geoms does.
- The *skid* of a touching geom in frame f is the horizontal displacement, from f to f + 1, of
  the geom-fixed material point that was nearest the floor in f (a foot rolling over heel or
  toe without slipping skids 0; one dragged along skids its drag). A foot's skid is its worst
  touching geom's. Skid speeds [cm/s] are skid * fps, over the touching foot-frames that have a
  next frame.
- Figures: touching share (touching foot-frames / all foot-frames), skid mean / p95 [cm/s],
  drag share (touching foot-frames skidding faster than DRAG_CM_S = 20 cm/s / touching
  foot-frames), skid per contact (sum of the skids over one contiguous touching run of a foot)
  median / p95 [cm], deepest penetration [mm].
- Sole tilt: while a foot is planted flat - touching, not dragging, and its sole not turning
  faster than ROLL_RAD_S = 1 rad/s (a foot rolling onto heel or toe turns several rad/s) - the
  angle between its sole normal and the floor's normal, median / p95 [deg]. The sole normal is
  the foot body's world "up" of the model's rest pose (qpos0), the pose whose feet stand flat.
- The source's figures are the same ones computed on points: each foot's heel (ankle) and toe
  joints of the scaled source are its "geoms", a point's distance to the floor is its height
  above the level it has when planted (its low percentile over the clip, `contacts`), its
  material point is the joint itself, and the sole tilt is the pitch of the heel-toe line away
  from its planted pitch.

`measure_feet` (a result on its model) and `measure_source_feet` (source joints) share
`foot_figures`, so both sides of a comparison are computed the same way. `hinge_jumps` counts
hinge steps over JUMP_RAD between frames, each with the source's step at that frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..contacts import contact_phases, estimate_ground_height
from ..errors import InvariantError, ModelError
from ..mjcf import subtree_bodies
from .feet import find_feet
from .geometry import GeomPoints

#: A geom touches the floor when its nearest point is within this distance of it [m].
TOUCH_M = 0.005
#: A touching foot-frame skidding faster than this drags [cm/s].
DRAG_CM_S = 20.0
#: A touching foot whose sole normal turns faster than this is rolling, not planted flat [rad/s].
ROLL_RAD_S = 1.0
#: A hinge step larger than this between two frames is a jump [rad].
JUMP_RAD = 0.3
#: mj_geomDistance looks this far for the nearest points [m] (farther reads as this).
SEARCH_M = 10.0
#: Worst frames listed per figure (for a reader who wants to look at them).
WORST_LISTED = 5


@dataclass(frozen=True, eq=False)
class FootMeasure:
    """Per-frame foot geometry of a clip and its figures (see the module docstring).

    touching: (F, 2) bool, left / right foot within TOUCH_M of the floor.
    clearance_m: (F, 2) distance of each foot's nearest geom (point) to the floor [m]; negative
        below it.
    skid_m: (F, 2) horizontal skid from f to f+1 of the touching foot's nearest material point
        [m]; 0 where not touching and in the last frame.
    tilt_deg: (F, 2) sole tilt against the floor [deg]; flat: (F, 2) bool, planted flat.
    fps: [1/s]; figures: JSON-ready dict (`foot_figures`).
    """

    touching: np.ndarray
    clearance_m: np.ndarray
    skid_m: np.ndarray
    tilt_deg: np.ndarray
    flat: np.ndarray
    fps: float
    figures: dict

    @property
    def skid_cm_s(self) -> np.ndarray:
        """(F, 2) skid speed [cm/s]."""
        return self.skid_m * self.fps * 100.0


def _pct(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q)) if values.size else 0.0


def foot_figures(
    touching: np.ndarray,
    clearance_m: np.ndarray,
    skid_m: np.ndarray,
    tilt_deg: np.ndarray,
    flat: np.ndarray,
    fps: float,
) -> dict:
    """The figures of the module docstring from per-frame (F, 2) arrays (see `FootMeasure`)."""
    frames = touching.shape[0]
    counted = touching.copy()
    counted[-1] = False  # the last frame has no next one to skid to
    speed = skid_m * fps * 100.0
    speeds = speed[counted]
    drag = counted & (speed > DRAG_CM_S)
    runs = [float(skid_m[a:b, k].sum()) * 100.0 for k in range(2) for a, b in contact_phases(touching[:, k])]
    runs_arr = np.array(runs)
    tilts = tilt_deg[flat]
    worst = np.argsort(np.where(counted, speed, -1.0), axis=None)[::-1][:WORST_LISTED]
    worst_frames = [
        {
            "frame": int(i // 2),
            "foot": ("left", "right")[int(i % 2)],
            "skid_cm_s": round(float(speed.flat[i]), 2),
            "clearance_mm": round(float(clearance_m.flat[i]) * 1e3, 2),
        }
        for i in worst
        if counted.flat[i] and speed.flat[i] > 0.0
    ]
    return {
        "touching_share": round(float(touching.mean()) if frames else 0.0, 4),
        "skid_mean_cm_s": round(float(speeds.mean()) if speeds.size else 0.0, 3),
        "skid_p95_cm_s": round(_pct(speeds, 95), 3),
        "drag_share": round(float(drag.sum()) / max(int(counted.sum()), 1), 4),
        "contacts": len(runs),
        "contact_skid_median_cm": round(_pct(runs_arr, 50), 3),
        "contact_skid_p95_cm": round(_pct(runs_arr, 95), 3),
        "penetration_max_mm": round(max(0.0, -float(clearance_m.min(initial=0.0))) * 1e3, 3),
        "flat_frames": int(flat.sum()),
        "tilt_median_deg": round(_pct(tilts, 50), 3),
        "tilt_p95_deg": round(_pct(tilts, 95), 3),
        "worst_frames": worst_frames,
    }


def _planted_flat(touching: np.ndarray, skid_m: np.ndarray, normals: np.ndarray, fps: float) -> np.ndarray:
    """(F, 2) touching, not dragging, sole normal (F, 2, 3) turning slower than ROLL_RAD_S."""
    turn = np.zeros(touching.shape)
    if touching.shape[0] > 1:
        cos = np.einsum("fki,fki->fk", normals[1:], normals[:-1]).clip(-1.0, 1.0)
        step = np.arccos(cos) * fps
        turn[:-1] = step
        turn[1:] = np.maximum(turn[1:], step)
    flat = touching & (skid_m * fps * 100.0 <= DRAG_CM_S) & (turn <= ROLL_RAD_S)
    if flat.shape[0] > 1:
        flat[-1] = False  # no next frame to tell a planted foot from a dragged one
    return flat


def _tilt_deg(normals: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(normals[..., 2].clip(-1.0, 1.0)))


def foot_collision_geoms(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Geom ids of `body`'s subtree that collide (contype or conaffinity set); all of its geoms
    when none does (a visual-only model still has a shape to stand on)."""
    inside = np.isin(model.geom_bodyid, subtree_bodies(model.body_parentid, body))
    colliding = inside & ((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    geoms = np.flatnonzero(colliding if colliding.any() else inside)
    if geoms.size == 0:
        raise ModelError(f"foot body {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)!r} carries no geoms")
    return geoms


def floor_geom(model: mujoco.MjModel) -> int | None:
    """The first plane geom of the world body, or None (the floor is then z = 0)."""
    planes = np.flatnonzero((model.geom_bodyid == 0) & (model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE))
    return int(planes[0]) if planes.size else None


def _feet_nearest(model: mujoco.MjModel, qpos: np.ndarray, feet: tuple[int, int], geoms: tuple[np.ndarray, ...]):
    """One `mj_kinematics` a frame for both feet. Per foot, for its geoms (`geoms[side]`), per
    frame and geom: distance to the floor (F, G) [m], nearest world point (F, G, 3), and the geom
    poses (F, G, 3), (F, G, 3, 3); and the feet's body rotations (F, 2, 3, 3)."""
    data = mujoco.MjData(model)
    floor = floor_geom(model)
    frames = qpos.shape[0]
    every = np.concatenate(geoms)
    dist = np.empty((frames, every.size))
    nearest = np.empty((frames, every.size, 3))
    gpos = np.empty((frames, model.ngeom, 3))
    gmat = np.empty((frames, model.ngeom, 9))
    body_mat = np.empty((frames, 2, 9))
    bodies = list(feet)
    fromto = np.zeros(6)
    pairs = [(k, int(g)) for k, g in enumerate(every)]
    for f in range(frames):
        data.qpos[:] = qpos[f]
        mujoco.mj_kinematics(model, data)
        gpos[f], gmat[f] = data.geom_xpos, data.geom_xmat
        body_mat[f] = data.xmat[bodies]
        if floor is None:
            continue
        for k, g in pairs:
            dist[f, k] = mujoco.mj_geomDistance(model, data, g, floor, SEARCH_M, fromto)
            nearest[f, k] = fromto[:3]
    gmat = gmat.reshape(frames, -1, 3, 3)
    if floor is None:  # no floor geom: the plane z = 0, and each geom's lowest support point
        points = GeomPoints.from_model(model)
        world = points.world_points(model, gpos, gmat)
        for k, g in enumerate(every):
            own = world[:, points.point_geom == g]
            if own.shape[1] == 0:
                raise ModelError(f"geom {int(g)} of a foot has no support points (type {int(model.geom_type[g])})")
            low = np.argmin(own[:, :, 2], axis=1)
            nearest[:, k] = own[np.arange(frames), low]
            dist[:, k] = nearest[:, k, 2]
    per_foot = []
    first = 0
    for own in geoms:
        cols = slice(first, first + own.size)
        per_foot.append((dist[:, cols], nearest[:, cols], gpos[:, own], gmat[:, own]))
        first += own.size
    return per_foot, body_mat.reshape(frames, 2, 3, 3)


def _check_motion(qpos: np.ndarray, fps: float, nq: int) -> tuple[np.ndarray, float]:
    qpos = np.asarray(qpos, float)
    if qpos.ndim != 2 or qpos.shape[0] < 1 or qpos.shape[1] != nq:
        raise InvariantError("qpos", f"shape (F>=1, nq={nq})", f"shape {qpos.shape}")
    if not np.all(np.isfinite(qpos)):
        raise InvariantError("qpos", "finite values", "NaN or infinite entries")
    if not (np.isfinite(fps) and fps > 0):
        raise InvariantError("fps", "a positive frame rate", repr(fps))
    return qpos, float(fps)


def measure_feet(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    fps: float,
    feet: tuple[int, int] | None = None,
    roles: dict[str, str] | None = None,
) -> FootMeasure:
    """Foot contact figures of a motion on `model`, from its geometry alone (module docstring).

    qpos: (F, nq) in the model's qpos order; fps [1/s]; feet: body ids (left, right), or roles
    ({"left_ankle": body name, ...}) for the foot search of `validation.feet.find_feet`.
    """
    qpos, fps = _check_motion(qpos, fps, model.nq)
    feet = feet if feet is not None else find_feet(model, roles)
    frames = qpos.shape[0]
    touching = np.zeros((frames, 2), bool)
    clearance = np.zeros((frames, 2))
    skid = np.zeros((frames, 2))
    rest = mujoco.MjData(model)
    mujoco.mj_kinematics(model, rest)
    normals = np.zeros((frames, 2, 3))
    geoms = tuple(foot_collision_geoms(model, int(body)) for body in feet)
    per_foot, body_mat = _feet_nearest(model, qpos, (int(feet[0]), int(feet[1])), geoms)
    for side, body in enumerate(feet):
        dist, nearest, gpos, gmat = per_foot[side]
        touch = dist <= TOUCH_M
        local = np.einsum("fgji,fgj->fgi", gmat, nearest - gpos)  # R^T (p - x): geom-fixed point
        moved = gpos[1:] + np.einsum("fgij,fgj->fgi", gmat[1:], local[:-1])
        step = np.linalg.norm((moved - nearest[:-1])[..., :2], axis=-1)
        step = np.where(touch[:-1], step, 0.0)
        touching[:, side] = touch.any(axis=1)
        clearance[:, side] = dist.min(axis=1)
        skid[:-1, side] = step.max(axis=1, initial=0.0)
        up_local = rest.xmat[body].reshape(3, 3).T @ np.array([0.0, 0.0, 1.0])
        normals[:, side] = body_mat[:, side] @ up_local
    flat = _planted_flat(touching, skid, normals, fps)
    tilt = _tilt_deg(normals)
    return FootMeasure(
        touching, clearance, skid, tilt, flat, fps, foot_figures(touching, clearance, skid, tilt, flat, fps)
    )


def measure_source_feet(
    heel_pos: np.ndarray, toe_pos: np.ndarray, fps: float, planted_percentile: float = 5.0
) -> FootMeasure:
    """The same figures on the scaled source's foot joints (module docstring).

    heel_pos, toe_pos: (F, 2, 3) world [m], left / right ankle and toe joints (after scaling and
    the run's height offset). A point's planted level is its `planted_percentile` height over
    the clip, no lower than the clip's ground (`contacts.estimate_ground_height`).
    """
    heel = np.asarray(heel_pos, float)
    toe = np.asarray(toe_pos, float)
    for what, arr in (("heel_pos", heel), ("toe_pos", toe)):
        if arr.ndim != 3 or arr.shape[1:] != (2, 3) or arr.shape[0] < 1:
            raise InvariantError(what, "shape (F>=1, 2, 3) [m] (left, right)", f"shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvariantError(what, "finite positions", "NaN or infinite entries")
    if heel.shape != toe.shape:
        raise InvariantError("toe_pos", f"shape {heel.shape} like heel_pos", f"shape {toe.shape}")
    fps = float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise InvariantError("fps", "a positive frame rate", repr(fps))
    points = np.stack([heel, toe], axis=2)  # (F, 2 feet, 2 points, 3)
    ground = estimate_ground_height(points.reshape(points.shape[0], -1, 3))
    level = np.maximum(np.percentile(points[..., 2], planted_percentile, axis=0), ground)  # (2, 2)
    dist = points[..., 2] - level
    touch = dist <= TOUCH_M
    step = np.linalg.norm(np.diff(points[..., :2], axis=0), axis=-1)
    step = np.where(touch[:-1], step, 0.0)
    frames = points.shape[0]
    skid = np.zeros((frames, 2))
    skid[:-1] = step.max(axis=2)
    touching = touch.any(axis=2)
    clearance = dist.min(axis=2)
    # The heel-toe line's pitch away from its planted pitch, as a unit "sole normal".
    along = points[:, :, 1] - points[:, :, 0]
    horizontal = np.maximum(np.linalg.norm(along[..., :2], axis=-1), 1e-9)
    rise = dist[:, :, 1] - dist[:, :, 0]
    pitch = np.arctan2(rise, horizontal)
    normals = np.stack([np.sin(pitch), np.zeros_like(pitch), np.cos(pitch)], axis=-1)
    flat = _planted_flat(touching, skid, normals, fps)
    tilt = _tilt_deg(normals)
    return FootMeasure(
        touching, clearance, skid, tilt, flat, fps, foot_figures(touching, clearance, skid, tilt, flat, fps)
    )


def hover(result: FootMeasure, source: FootMeasure, limit_m: float = 0.01) -> dict:
    """Foot-frames where the source's foot touches its floor but the result's foot is more than
    `limit_m` above the floor: their count, share of the source's touching foot-frames, and the
    highest such clearance [mm]."""
    if result.touching.shape != source.touching.shape:
        raise InvariantError("source measure", f"shape {result.touching.shape}", f"shape {source.touching.shape}")
    high = source.touching & (result.clearance_m > limit_m)
    return {
        "frames": int(high.sum()),
        "share": round(float(high.sum()) / max(int(source.touching.sum()), 1), 4),
        "max_mm": round(float(result.clearance_m[source.touching].max(initial=0.0)) * 1e3, 3),
        "first_frames": [int(f) for f in np.flatnonzero(high.any(axis=1))[:WORST_LISTED]],
    }


def hinge_columns(model: mujoco.MjModel) -> tuple[np.ndarray, tuple[str, ...]]:
    """qpos columns of the hinge joints and their names."""
    hinges = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) or f"joint{j}" for j in hinges)
    return model.jnt_qposadr[hinges].astype(np.int64), names


def hinge_jumps(model: mujoco.MjModel, qpos: np.ndarray, source_step_rad: np.ndarray | None = None) -> dict:
    """Every hinge step over JUMP_RAD between consecutive frames, with the source's step there.

    source_step_rad: (F-1,) the largest local rotation change of the mapped source joints from
    frame f to f+1 [rad] (None when the source is not at hand). Returns the count, how many
    happen where the source itself turns less than JUMP_RAD, the largest step, and the largest
    few as {frame, joint, step_rad, source_step_rad}.
    """
    qpos = np.asarray(qpos, float)
    cols, names = hinge_columns(model)
    if qpos.shape[0] < 2 or cols.size == 0:
        return {"count": 0, "source_still": 0, "max_rad": 0.0, "largest": []}
    steps = np.abs(np.diff(qpos[:, cols], axis=0))
    frame, joint = np.nonzero(steps > JUMP_RAD)
    source = None if source_step_rad is None else np.asarray(source_step_rad, float)
    if source is not None and source.shape != (qpos.shape[0] - 1,):
        raise InvariantError("source_step_rad", f"shape ({qpos.shape[0] - 1},)", f"shape {source.shape}")
    order = np.argsort(steps[frame, joint])[::-1][:WORST_LISTED]
    largest = [
        {
            "frame": int(frame[i]),
            "joint": names[joint[i]],
            "step_rad": round(float(steps[frame[i], joint[i]]), 4),
            "source_step_rad": None if source is None else round(float(source[frame[i]]), 4),
        }
        for i in order
    ]
    still = int(np.count_nonzero(source[frame] < JUMP_RAD)) if source is not None else None
    return {
        "count": int(frame.size),
        "source_still": still,
        "max_rad": round(float(steps.max()), 4),
        "largest": largest,
    }
