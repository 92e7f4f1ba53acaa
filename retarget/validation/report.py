"""The validation report and its JSON form."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvariantError
from .dynamic import DynamicReport
from .kinematic import KinematicReport
from .rollout import RolloutReport
from .verdict import Check, Verdict

REPORT_VERSION = 1


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """Everything `validate` found about one clip on one model.

    verdict: `Verdict.PASS` or `Verdict.FAIL` (a plain "pass"/"fail" is converted); failed: names of the failed checks; checks: every check with its
    reason. kinematic / dynamic / rollout: per-frame arrays and summary figures of each family
    (dynamic is None for a motion that was not analysed dynamically, rollout None when skipped).
    feet: (left, right) body names; frames, fps [1/s]; seconds: wall time of each pass [s].
    """

    verdict: Verdict
    failed: tuple[str, ...]
    checks: tuple[Check, ...]
    frames: int
    fps: float
    feet: tuple[str, str]
    kinematic: KinematicReport
    dynamic: DynamicReport | None
    rollout: RolloutReport | None
    seconds: dict
    model: dict

    def __post_init__(self) -> None:
        if self.verdict not in (Verdict.PASS, Verdict.FAIL):
            raise InvariantError("ValidationReport.verdict", "'pass' or 'fail'", repr(self.verdict))
        object.__setattr__(self, "verdict", Verdict(self.verdict))

    @property
    def passed(self) -> bool:
        return self.verdict is Verdict.PASS


def _clean(value):
    """JSON-safe: numpy to Python, non-finite floats to None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    return value


def to_json(report: ValidationReport, per_frame: bool = True) -> dict:
    """JSON-ready dict: top-level "verdict", "failed", "checks", one section per family with
    its "summary" and (with `per_frame`) its per-frame arrays."""
    kin = report.kinematic
    out: dict[str, Any] = {
        "report_version": REPORT_VERSION,
        "verdict": report.verdict.value,
        "failed": list(report.failed),
        "checks": [
            {"name": c.name, "passed": c.passed, "skipped": c.skipped, "reason": c.reason} for c in report.checks
        ],
        "frames": report.frames,
        "fps": report.fps,
        "feet": list(report.feet),
        "model": report.model,
        "seconds": report.seconds,
        "kinematic": {"summary": kin.summary, "contacts_given": kin.contacts_given},
        "dynamic": None,
        "rollout": None,
    }
    if per_frame:
        out["kinematic"]["per_frame"] = {
            "penetration_m": kin.penetration_m,
            "self_penetration_m": kin.self_penetration_m,
            "foot_height_m": kin.foot_height_m,
            "contacts": kin.contacts,
            "floating": kin.floating,
            "skate_cm_s": kin.skate_cm_s,
            "limit_excess_rad": kin.limit_excess_rad,
            "body_speed_m_s": kin.body_speed_m_s,
            "joint_speed_rad_s": kin.joint_speed_rad_s,
        }
    if report.dynamic is not None:
        dyn = report.dynamic
        out["dynamic"] = {"summary": dyn.summary}
        if per_frame:
            out["dynamic"]["per_frame"] = {
                "residual_force": dyn.residual_force,
                "residual_torque": dyn.residual_torque,
                "residual_force_raw": dyn.residual_force_raw,
                "residual_torque_raw": dyn.residual_torque_raw,
                "support_force_n": dyn.support_force_n,
                "torque_ratio": dyn.torque_ratio,
            }
    if report.rollout is not None:
        roll = report.rollout
        out["rollout"] = {"summary": roll.summary}
        if per_frame:
            out["rollout"]["per_frame"] = {
                "joint_error_rad": roll.joint_error_rad,
                "root_error_m": roll.root_error_m,
                "root_height_error_m": roll.root_height_error_m,
                "head_height_error_m": roll.head_height_error_m,
                "effector_error_m": roll.effector_error_m,
                "on_track": roll.on_track,
                "contact_force_n": roll.contact_force_n,
                "planned_force_n": roll.planned_force_n,
                "contacts": roll.contacts,
                "assist_force": roll.assist_force,
                "assist_torque": roll.assist_torque,
                "torque_ratio": roll.torque_ratio,
            }
    return _clean(out)


def per_frame_metrics(report: ValidationReport) -> dict[str, np.ndarray]:
    """(F,) series by name, e.g. for `write_result_mcap(..., validation=...)`."""
    kin = report.kinematic
    out = {
        "penetration_m": kin.penetration_m,
        "self_penetration_m": kin.self_penetration_m,
        "left_foot_height_m": kin.foot_height_m[:, 0],
        "right_foot_height_m": kin.foot_height_m[:, 1],
        "left_skate_cm_s": kin.skate_cm_s[:, 0],
        "right_skate_cm_s": kin.skate_cm_s[:, 1],
        "limit_excess_rad": kin.limit_excess_rad,
        "body_speed_m_s": kin.body_speed_m_s,
        "joint_speed_rad_s": kin.joint_speed_rad_s,
    }
    if report.dynamic is not None:
        out.update(
            residual_force=report.dynamic.residual_force,
            residual_torque=report.dynamic.residual_torque,
            torque_ratio=report.dynamic.torque_ratio,
        )
    return out
