"""Kinematic checks: floor and self penetration, floating, foot skate, joint limits, speeds.

One pass over the frames runs `mj_kinematics` and `mj_collision` (on the all-collidable copy of
the model) and keeps the poses; every figure is then computed on whole arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .. import progress
from ..mjcf import joint_limit_excess
from .config import KinematicThresholds
from .foot_geometry import FootMeasure, measure_feet
from .prepared import PreparedModel

#: Frames between progress reports (a terminal shows them; see retarget.progress).
PROGRESS_EVERY = 256


@dataclass(frozen=True, eq=False)
class KinematicPass:
    """Per-frame poses kept for the later passes (not part of the report).

    xpos: (F, B, 3) world body positions [m]; xmat: (F, B, 3, 3) world body orientations.
    points: (F, P, 3) world support points [m] (see `geometry`).
    dq: (F-1, nv) tangent-space displacement between consecutive frames (mj_differentiatePos).
    self_depth: (F,) deepest self-penetration [m] (0 when none).
    """

    xpos: np.ndarray
    xmat: np.ndarray
    points: np.ndarray
    dq: np.ndarray
    self_depth: np.ndarray


@dataclass(frozen=True, eq=False)
class KinematicReport:
    """Kinematic figures; per-frame arrays have F rows.

    penetration_m: (F,) deepest geom below the floor [m] (0 when none).
    self_penetration_m: (F,) deepest overlap of non-adjacent bodies [m].
    foot_height_m: (F, 2) height of each foot's lowest point (left, right) [m].
    contacts: (F, 2) bool, the planted flags used (given, or detected by height when not given).
    floating: (F, 2) bool, planted but higher than the threshold.
    skate_cm_s: (F, 2) horizontal speed of the foot's lowest material point [cm/s] in the frames
    the labels call planted (extra information); 0 outside the frames evaluated (inside a
    contact phase); skate_evaluated: (F, 2) bool.
    feet: the foot measure from geometry alone (`foot_geometry.measure_feet`), which the
    foot_skate check uses.
    limit_excess_rad: (F,) largest excess of a limited joint over its range [rad or m].
    body_speed_m_s: (F,) fastest body between the previous frame and this one (0 at frame 0).
    joint_speed_rad_s: (F,) fastest rotational dof likewise.
    """

    penetration_m: np.ndarray
    self_penetration_m: np.ndarray
    foot_height_m: np.ndarray
    contacts: np.ndarray
    contacts_given: bool
    floating: np.ndarray
    skate_cm_s: np.ndarray
    skate_evaluated: np.ndarray
    limit_excess_rad: np.ndarray
    body_speed_m_s: np.ndarray
    joint_speed_rad_s: np.ndarray
    summary: dict
    feet: FootMeasure | None = None


def kinematic_pass(prep: PreparedModel, qpos: np.ndarray) -> KinematicPass:
    model = prep.model_kin
    data = mujoco.MjData(model)
    f = qpos.shape[0]
    xpos = np.empty((f, model.nbody, 3))
    xmat = np.empty((f, model.nbody, 9))
    gpos = np.empty((f, model.ngeom, 3))
    gmat = np.empty((f, model.ngeom, 9))
    self_depth = np.zeros(f)
    allowed = prep.self_pair_allowed
    for i in range(f):
        if i % PROGRESS_EVERY == 0:
            progress.report("validating: kinematics", i, f)
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        xpos[i] = data.xpos
        xmat[i] = data.xmat
        gpos[i] = data.geom_xpos
        gmat[i] = data.geom_xmat
        if data.ncon:
            pairs = data.contact.geom
            keep = allowed[pairs[:, 0], pairs[:, 1]]
            if keep.any():
                self_depth[i] = max(0.0, -float(data.contact.dist[keep].min()))
    progress.report("validating: kinematics", f, f)
    dq = np.empty((max(f - 1, 0), model.nv))
    for i in range(f - 1):
        mujoco.mj_differentiatePos(model, dq[i], 1.0, qpos[i], qpos[i + 1])
    points = prep.points.world_points(model, gpos, gmat.reshape(f, -1, 3, 3))
    return KinematicPass(xpos, xmat.reshape(f, -1, 3, 3), points, dq, self_depth)


def foot_lowest(prep: PreparedModel, kp: KinematicPass) -> tuple[np.ndarray, np.ndarray]:
    """Lowest point of each foot: heights (F, 2) [m] and world points (F, 2, 3)."""
    f = kp.points.shape[0]
    heights = np.empty((f, 2))
    lowest = np.empty((f, 2, 3))
    for side in (0, 1):
        pts = kp.points[:, prep.point_side == side]
        k = np.argmin(pts[:, :, 2], axis=1)
        lowest[:, side] = pts[np.arange(f), k]
        heights[:, side] = lowest[:, side, 2]
    return heights, lowest


def _skate(
    prep: PreparedModel, kp: KinematicPass, lowest: np.ndarray, contacts: np.ndarray, fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal speed of the foot point touching the floor, moving rigidly with the foot.

    Using the material point (not the lowest point itself, which hops between heel and toe as
    the foot rolls) makes a foot that rolls without slipping read zero.
    """
    f = lowest.shape[0]
    speed = np.zeros((f, 2))
    evaluated = np.zeros((f, 2), bool)
    if f < 3:
        return speed, evaluated
    for side, body in enumerate(prep.feet):
        x = kp.xpos[:, body]
        r = kp.xmat[:, body]
        local = np.einsum("fji,fj->fi", r, lowest[:, side] - x)  # R^T (p - x)
        ahead = x[2:] + np.einsum("fij,fj->fi", r[2:], local[1:-1])
        behind = x[:-2] + np.einsum("fij,fj->fi", r[:-2], local[1:-1])
        v = (ahead - behind) * (fps / 2.0)
        speed[1:-1, side] = np.linalg.norm(v[:, :2], axis=1) * 100.0
        c = contacts[:, side]
        evaluated[1:-1, side] = c[:-2] & c[1:-1] & c[2:]
    speed[~evaluated] = 0.0
    return speed, evaluated


def _fraction(mask: np.ndarray, of: np.ndarray | None = None) -> float:
    total = int(of.sum()) if of is not None else mask.size
    return float(mask.sum()) / total if total else 0.0


def _stat(values: np.ndarray, fn, default: float = 0.0) -> float:
    return float(fn(values)) if values.size else default


def kinematic_checks(
    prep: PreparedModel,
    kp: KinematicPass,
    qpos: np.ndarray,
    fps: float,
    contacts: np.ndarray | None,
    th: KinematicThresholds,
) -> KinematicReport:
    f = qpos.shape[0]
    geom_low = kp.points[:, :, 2].min(axis=1) if kp.points.shape[1] else np.zeros(f)
    penetration = np.maximum(-geom_low, 0.0)
    heights, lowest = foot_lowest(prep, kp)
    given = contacts is not None
    planted = np.asarray(contacts, bool) if given else heights <= th.float_height_m
    floating = planted & (heights > th.float_height_m)
    skate, evaluated = _skate(prep, kp, lowest, planted, fps)
    excess = joint_limit_excess(prep.model, qpos).max(axis=1, initial=0.0)
    body_speed = np.zeros(f)
    joint_speed = np.zeros(f)
    if f > 1:
        step = np.linalg.norm(np.diff(kp.xpos[:, 1:], axis=0), axis=2)
        body_speed[1:] = step.max(axis=1) * fps
        if prep.rot_dof.any():
            joint_speed[1:] = np.abs(kp.dq[:, prep.rot_dof]).max(axis=1) * fps
    feet = measure_feet(prep.model, qpos, fps, feet=prep.feet)
    skate_values = skate[evaluated]
    deep = penetration > th.penetration_depth_m
    summary = {
        "max_penetration_m": _stat(penetration, np.max),
        "penetrating_frames": int(deep.sum()),
        "penetrating_fraction": _fraction(deep),
        "max_self_penetration_m": _stat(kp.self_depth, np.max),
        "self_penetrating_frames": int((kp.self_depth > th.self_penetration_m).sum()),
        "self_penetrating_fraction": _fraction(kp.self_depth > th.self_penetration_m),
        "planted_foot_frames": int(planted.sum()),
        "floating_foot_frames": int(floating.sum()),
        "floating_fraction": _fraction(floating, planted),
        "max_planted_foot_height_m": _stat(heights[planted], np.max),
        "skate_frames": int(evaluated.sum()),
        "skate_mean_cm_s": _stat(skate_values, np.mean),
        "skate_p95_cm_s": _stat(skate_values, lambda v: np.percentile(v, 95)),
        "skate_max_cm_s": _stat(skate_values, np.max),
        "foot_geometry": feet.figures,
        "limit_violation_frames": int((excess > 0.0).sum()),
        "limit_violation_frames_over_tolerance": int((excess > th.joint_limit_tolerance_rad).sum()),
        "max_limit_excess_rad": _stat(excess, np.max),
        "max_body_speed_m_s": _stat(body_speed, np.max),
        "body_speed_frames_over": int((body_speed > th.max_body_speed_m_s).sum()),
        "max_joint_speed_rad_s": _stat(joint_speed, np.max),
        "joint_speed_frames_over": int((joint_speed > th.max_joint_speed_rad_s).sum()),
    }
    return KinematicReport(
        penetration_m=penetration,
        self_penetration_m=kp.self_depth,
        foot_height_m=heights,
        contacts=planted,
        contacts_given=given,
        floating=floating,
        skate_cm_s=skate,
        skate_evaluated=evaluated,
        limit_excess_rad=excess,
        body_speed_m_s=body_speed,
        joint_speed_rad_s=joint_speed,
        summary=summary,
        feet=feet,
    )
