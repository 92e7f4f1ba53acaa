"""Dynamic checks: the external "hand of god" wrench a motion needs, and joint torques.

Velocities and accelerations come from Savitzky-Golay derivatives of the trajectory unwrapped
in the tangent space: u_0 = 0, u_{f+1} = u_f + mj_differentiatePos(q_f, q_{f+1}), so the free
joint's quaternion and hinge angles are differentiated without wrap-around jumps. `mj_inverse`
(constraints disabled) then gives the generalised force the motion needs; on the free root it is
what the environment must supply. The contact support fit subtracts the best contact forces the
floor could supply: non-negative combinations of friction-pyramid edges at the support points of
planted feet (and of any geom touching the floor), solved per frame by NNLS on the root wrench,
weighted as fractions of body weight. What remains is the residual: |F| / (m g) and
|torque about the root| / (m g h). Joint torques are those of `mj_inverse` minus the joint-space
effect of the fitted contact forces, compared with the actuators' limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from scipy.optimize import nnls
from scipy.signal import savgol_filter

from .. import progress
from .config import DynamicThresholds
from .kinematic import KinematicPass
from .prepared import PreparedModel

#: Weight of the joint-torque rows (in fractions of each actuator's limit) against the root rows
#: (fractions of body weight) in the support fit: small, so they only choose among contact force
#: distributions that support the root equally well (e.g. where under the sole the load sits).
JOINT_ROW_WEIGHT = 0.03

#: Frames between progress reports (a terminal shows them; see retarget.progress).
PROGRESS_EVERY = 256


@dataclass(frozen=True, eq=False)
class DynamicReport:
    """Dynamic figures; per-frame arrays have F rows.

    residual_force_raw / residual_torque_raw: (F,) root wrench without contact support, as
    fractions of m g and m g h. residual_force / residual_torque: (F,) after contact support.
    support_force_n: (F,) total fitted contact force [N].
    torque_ratio: (F,) largest |joint torque| / actuator limit over limited dofs (> 1: over).
    joint_torque: (F, nv) joint-space force after contact support [N m or N].
    """

    residual_force_raw: np.ndarray
    residual_torque_raw: np.ndarray
    residual_force: np.ndarray
    residual_torque: np.ndarray
    support_force_n: np.ndarray
    torque_ratio: np.ndarray
    joint_torque: np.ndarray
    qvel: np.ndarray
    summary: dict


def smooth_derivatives(dq: np.ndarray, fps: float, window_s: float, polyorder: int) -> tuple[np.ndarray, np.ndarray]:
    """qvel (F, nv) [unit/s] and qacc (F, nv) [unit/s^2] from tangent displacements dq (F-1, nv)."""
    f = dq.shape[0] + 1
    nv = dq.shape[1]
    if f < 3:
        vel = np.zeros((f, nv))
        if f == 2:
            vel[:] = dq[0] * fps
        return vel, np.zeros((f, nv))
    u = np.concatenate([np.zeros((1, nv)), np.cumsum(dq, axis=0)])
    window = int(round(window_s * fps)) | 1
    window = min(max(window, 5), f if f % 2 else f - 1)
    order = min(polyorder, window - 1)
    dt = 1.0 / fps
    vel = savgol_filter(u, window, order, deriv=1, delta=dt, axis=0, mode="interp")
    acc = (
        savgol_filter(u, window, order, deriv=2, delta=dt, axis=0, mode="interp")
        if order >= 2
        else np.gradient(vel, dt, axis=0)
    )
    return vel, acc


def _edges(friction: float, n: int) -> np.ndarray:
    """(n, 3) unit edges of the friction pyramid around +Z."""
    angle = 2.0 * np.pi * np.arange(n) / n
    edges = np.stack([friction * np.cos(angle), friction * np.sin(angle), np.ones(n)], axis=1)
    return edges / np.linalg.norm(edges, axis=1, keepdims=True)


def dynamic_checks(
    prep: PreparedModel, kp: KinematicPass, qpos: np.ndarray, fps: float, planted: np.ndarray, th: DynamicThresholds
) -> DynamicReport:
    model = prep.model_inv
    data = mujoco.MjData(model)
    f = qpos.shape[0]
    qvel, qacc = smooth_derivatives(kp.dq, fps, th.smoothing_window_s, th.smoothing_polyorder)
    weight = prep.mass_kg * prep.gravity_m_s2
    lever = weight * prep.com_height_m
    edges = _edges(th.friction, th.cone_edges)
    n_e = len(edges)

    # support candidates: planted-foot points near the floor, or any point touching it
    heights = kp.points[:, :, 2]
    side = prep.point_side
    foot_ok = np.zeros(heights.shape, bool)
    for s in (0, 1):
        foot_ok[:, side == s] = planted[:, s : s + 1] & (heights[:, side == s] <= th.support_height_m)
    support = foot_ok | (heights <= th.touch_height_m)
    point_body = model.geom_bodyid[prep.points.point_geom]

    raw_f = np.zeros(f)
    raw_t = np.zeros(f)
    res_f = np.zeros(f)
    res_t = np.zeros(f)
    support_n = np.zeros(f)
    torque = np.empty((f, model.nv))
    root = prep.root_dof
    # scale of the root rows (fractions of m g, m g h) and of the joint rows (fractions of the
    # actuator limit, weighted down so that they only pick among equally good root fits)
    row_scale = np.concatenate([np.full(3, 1.0 / weight), np.full(3, 1.0 / lever)])
    lim = np.flatnonzero(prep.limited)
    lim_scale = JOINT_ROW_WEIGHT / np.maximum(np.maximum(-prep.torque_lo[lim], prep.torque_hi[lim]), 1e-9)
    jacp = np.empty((3, model.nv))
    for i in range(f):
        if i % PROGRESS_EVERY == 0:
            progress.report("validating: dynamics", i, f)
        data.qpos[:] = qpos[i]
        data.qvel[:] = qvel[i]
        data.qacc[:] = qacc[i]
        mujoco.mj_inverse(model, data)
        qfrc = data.qfrc_inverse
        torque[i] = qfrc
        if root < 0:
            continue
        wrench = qfrc[root : root + 6] * row_scale  # torque in the root frame: its norm is frame-free
        raw_f[i] = np.linalg.norm(wrench[:3])
        raw_t[i] = np.linalg.norm(wrench[3:])
        idx = np.flatnonzero(support[i])
        if idx.size == 0:
            res_f[i], res_t[i] = raw_f[i], raw_t[i]
            continue
        # generalised force of a unit force along each pyramid edge at each support point: J^T e
        cols = np.empty((model.nv, idx.size * n_e))
        for k, p in enumerate(idx):
            mujoco.mj_jac(model, data, jacp, None, kp.points[i, p], int(point_body[p]))
            cols[:, k * n_e : (k + 1) * n_e] = jacp.T @ edges.T
        a = np.vstack([cols[root : root + 6] * row_scale[:, None], cols[lim] * lim_scale[:, None]])
        b = np.concatenate([wrench, qfrc[lim] * lim_scale])
        lam, _ = nnls(a, b, maxiter=50 * a.shape[1])
        res = wrench - a[:6] @ lam
        res_f[i] = np.linalg.norm(res[:3])
        res_t[i] = np.linalg.norm(res[3:])
        support_n[i] = float(np.linalg.norm((lam.reshape(idx.size, n_e) @ edges).sum(axis=0)))
        torque[i] -= cols @ lam

    progress.report("validating: dynamics", f, f)
    per = torque_ratios(prep, torque)
    ratio = per.max(axis=1) if per.shape[1] else np.zeros(f)
    summary = {
        "body_weight_n": weight,
        "lever_m": prep.com_height_m,
        "residual_force_median": float(np.median(res_f)),
        "residual_force_p95": float(np.percentile(res_f, 95)),
        "residual_force_max": float(res_f.max()),
        "residual_torque_median": float(np.median(res_t)),
        "residual_torque_p95": float(np.percentile(res_t, 95)),
        "residual_torque_max": float(res_t.max()),
        "residual_force_raw_median": float(np.median(raw_f)),
        "residual_force_raw_p95": float(np.percentile(raw_f, 95)),
        "residual_torque_raw_median": float(np.median(raw_t)),
        "residual_torque_raw_p95": float(np.percentile(raw_t, 95)),
        **_torque_summary(prep, torque, per),
    }
    if root < 0:
        summary["note"] = "fixed-base model: no root residual"
    return DynamicReport(raw_f, raw_t, res_f, res_t, support_n, ratio, torque, qvel, summary)


def torque_ratios(prep: PreparedModel, torque: np.ndarray) -> np.ndarray:
    """(F, L) |joint torque| / the actuator limit in its direction, for the L limited dofs.

    A dof that cannot push in the needed direction at all reads 1e6 ("a million times over").
    """
    lim = np.flatnonzero(prep.limited)
    tau = torque[:, lim]
    scale = np.where(tau >= 0, prep.torque_hi[lim], -prep.torque_lo[lim])
    safe = np.where(scale > 0, scale, 1.0)
    return np.where(scale > 0, np.abs(tau) / safe, np.where(tau != 0, 1e6, 0.0))


def _torque_summary(prep: PreparedModel, torque: np.ndarray, per: np.ndarray) -> dict:
    ratio = per.max(axis=1) if per.shape[1] else np.zeros(per.shape[0])
    over = ratio > 1.0
    out: dict[str, Any] = {
        "torque_over_frames": int(over.sum()),
        "torque_over_fraction": float(over.mean()) if over.size else 0.0,
        "max_torque_ratio": float(ratio.max()) if ratio.size else 0.0,
        "worst_joint": None,
        "worst_joint_ratio": 0.0,
        "worst_joint_over_fraction": 0.0,
    }
    lim = np.flatnonzero(prep.limited)
    if lim.size:
        worst = int(np.argmax(per.max(axis=0)))
        out.update(
            worst_joint=prep.dof_names[lim[worst]],
            worst_joint_ratio=float(per[:, worst].max()),
            worst_joint_over_fraction=float((per[:, worst] > 1.0).mean()),
        )
    unact = np.flatnonzero(~prep.actuated & ~_free_dofs(prep))
    if unact.size:
        out["unactuated_max_torque"] = {prep.dof_names[d]: float(np.abs(torque[:, d]).max()) for d in unact}
    return out


def _free_dofs(prep: PreparedModel) -> np.ndarray:
    mask = np.zeros(prep.model.nv, bool)
    if prep.root_dof >= 0:
        mask[prep.root_dof : prep.root_dof + 6] = True
    return mask
