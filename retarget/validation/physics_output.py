"""The simulated motion of the rollout written as a retarget result (`--physics-output`).

What the tracker did under physics: the same model, frames and names as the input result, with
the simulated generalised positions, their body poses (forward kinematics), the feet in contact
with the floor in the simulation, and the effector errors measured against the input's effector
targets. It covers the frames simulated: the whole clip, or up to the fall (with root assistance
the tracker does not fall). `info["physics"]` records how it was made.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from ..errors import RetargetError
from ..result import RetargetResult, Support
from .report import ValidationReport


def _effector_bodies(result: RetargetResult) -> np.ndarray:
    """Body index of each effector: the body whose input position sits on the effector's targets
    (each effector is solved at its body's origin), by median distance over the frames."""
    if not result.effector_names:
        return np.zeros(0, int)
    dist = np.linalg.norm(result.body_pos[:, :, None, :] - result.effector_targets[:, None, :, :], axis=-1)
    return np.argmin(np.median(dist, axis=0), axis=0)


def physics_result(result: RetargetResult, report: ValidationReport, model: mujoco.MjModel) -> RetargetResult:
    """The rollout of `report` (validated from `result` on `model`) as a `RetargetResult`."""
    roll = report.rollout
    if roll is None:
        raise RetargetError("--physics-output needs the physics rollout (drop --no-rollout / set rollout.enabled)")
    qpos = roll.qpos
    s = qpos.shape[0]
    ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in result.body_names])
    if np.any(ids < 0):
        missing = [n for n, i in zip(result.body_names, ids) if i < 0]
        raise RetargetError(f"the result's bodies {missing[:5]} are not in the model it was validated on")
    data = mujoco.MjData(model)
    body_pos = np.empty((s, len(ids), 3))
    body_quat = np.empty((s, len(ids), 4))
    for k in range(s):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        body_pos[k] = data.xpos[ids]
        body_quat[k] = data.xquat[ids]
    contacts = np.asarray(roll.contacts, bool)
    support = np.full(s, int(Support.PELVIS))
    support[contacts[:, 0] & ~contacts[:, 1]] = int(Support.LEFT)
    support[contacts[:, 1] & ~contacts[:, 0]] = int(Support.RIGHT)
    support[contacts[:, 0] & contacts[:, 1]] = int(Support.BOTH)
    targets = result.effector_targets[:s]
    bodies = _effector_bodies(result)
    errors = np.linalg.norm(body_pos[:, bodies] - targets, axis=-1) if bodies.size else np.zeros((s, 0))
    summary = roll.summary
    info = dict(result.info)
    info["physics"] = {
        "made_by": "retarget validate --physics-output (whole-body QP tracker, retarget/validation/tracker.py)",
        "frames": s,
        "input_frames": result.num_frames,
        "assist": summary["assist"],
        "fell": summary["fell"],
        "fall_frame": summary["fall_frame"],
        "fall_check": summary["fall_check"],
        "tracked_fraction": summary["tracked_fraction"],
        "joint_error_mean_rad": summary["joint_error_mean_rad"],
        "root_error_mean_m": summary["root_error_mean_m"],
        "assist_force_median": summary["assist_force_median"],
        "assist_force_peak": summary["assist_force_peak"],
        "timestep_s": summary["timestep_s"],
    }
    return replace(
        result,
        qpos=qpos,
        body_pos=body_pos,
        body_quat=body_quat,
        contacts=contacts,
        support=support,
        effector_error=errors,
        effector_targets=targets,
        source_pos=None if result.source_pos is None else result.source_pos[:s],
        com_margin=None,
        info=info,
    )
