"""Turn the figures into named pass/fail checks against the configured thresholds."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: `Verdict` is imported where the physics stack is not
    from .config import ValidationConfig
    from .dynamic import DynamicReport
    from .kinematic import KinematicReport
    from .rollout import RolloutReport


class Verdict(StrEnum):
    """The outcome of a validation. Its value is the string the JSON summaries and the batch
    CSV carry ("pass", "fail", "error"), and it compares equal to that string."""

    PASS = "pass"
    FAIL = "fail"
    #: The validation could not run (`retarget run --validate` on a result it cannot check);
    #: never the verdict of a `ValidationReport`.
    ERROR = "error"

    @classmethod
    def of(cls, found: Iterable[Check]) -> Verdict:
        """FAIL when any check failed, else PASS."""
        return cls.FAIL if any(not c.passed for c in found) else cls.PASS


@dataclass(frozen=True)
class Check:
    """One verdict line: `reason` states the figures against their limits."""

    name: str
    passed: bool
    reason: str
    skipped: bool = False


def _limit(name: str, parts: list[tuple[str, float, float, str]]) -> Check:
    """Pass when every (label, value, limit, unit) has value <= limit."""
    failed = [p for p in parts if not p[1] <= p[2]]
    shown = failed or parts
    op = ">" if failed else "<="
    reason = "; ".join(f"{label} {value:.4g}{unit} {op} {limit:.4g}{unit}" for label, value, limit, unit in shown)
    return Check(name, not failed, reason)


def _foot_skate(ks: dict, k) -> Check:
    """Skid measured on the geometry (`foot_geometry`); the labelled skate is extra information."""
    g = ks["foot_geometry"]
    check = _limit(
        "foot_skate",
        [
            ("mean skid", g["skid_mean_cm_s"], k.max_skate_mean_cm_s, " cm/s"),
            ("p95 skid", g["skid_p95_cm_s"], k.max_skate_p95_cm_s, " cm/s"),
            ("share of touching foot-frames dragging over 20 cm/s", g["drag_share"], k.max_drag_fraction, ""),
            ("p95 skid per contact", g["contact_skid_p95_cm"], k.max_contact_skid_p95_cm, " cm"),
        ],
    )
    return Check(
        check.name, check.passed, f"{check.reason} (on the planted labels: mean {ks['skate_mean_cm_s']:.4g} cm/s)"
    )


def checks(
    kin: KinematicReport,
    dyn: DynamicReport | None,
    roll: RolloutReport | None,
    config: ValidationConfig,
    free_root: bool = True,
) -> tuple[Check, ...]:
    k, d = config.kinematic, config.dynamic
    ks = kin.summary
    out = [
        _limit(
            "floor_penetration",
            [
                ("max depth", ks["max_penetration_m"], k.max_penetration_m, " m"),
                (
                    f"share of frames deeper than {k.penetration_depth_m} m",
                    ks["penetrating_fraction"],
                    k.max_penetrating_fraction,
                    "",
                ),
            ],
        ),
        _limit(
            "self_penetration",
            [
                (
                    f"share of frames with overlaps over {k.self_penetration_m} m",
                    ks["self_penetrating_fraction"],
                    k.max_self_penetrating_fraction,
                    "",
                )
            ],
        ),
        _limit(
            "floating",
            [
                (
                    f"share of planted foot-frames higher than {k.float_height_m} m",
                    ks["floating_fraction"],
                    k.max_floating_fraction,
                    "",
                )
            ],
        ),
        _foot_skate(ks, k),
        _limit("joint_limits", [("max excess", ks["max_limit_excess_rad"], k.joint_limit_tolerance_rad, " rad")]),
        _limit(
            "speeds",
            [
                ("max body speed", ks["max_body_speed_m_s"], k.max_body_speed_m_s, " m/s"),
                ("max joint speed", ks["max_joint_speed_rad_s"], k.max_joint_speed_rad_s, " rad/s"),
            ],
        ),
    ]
    if dyn is not None and free_root:
        ds = dyn.summary
        out.append(
            _limit(
                "root_residual",
                [
                    ("median force", ds["residual_force_median"], d.max_residual_force_median, " m g"),
                    ("p95 force", ds["residual_force_p95"], d.max_residual_force_p95, " m g"),
                    ("median torque", ds["residual_torque_median"], d.max_residual_torque_median, " m g h"),
                    ("p95 torque", ds["residual_torque_p95"], d.max_residual_torque_p95, " m g h"),
                ],
            )
        )
    else:
        out.append(Check("root_residual", True, "not applicable (fixed-base model)", skipped=True))
    if dyn is not None:
        ds = dyn.summary
        check = _limit(
            "torque_limits",
            [("share of frames over an actuator limit", ds["torque_over_fraction"], d.max_torque_over_fraction, "")],
        )
        if ds["worst_joint"] is not None:
            check = Check(
                check.name,
                check.passed,
                f"{check.reason} (worst: {ds['worst_joint']} at {ds['worst_joint_ratio']:.3g}x its limit)",
            )
        out.append(check)
    out.extend(rollout_checks(roll, config))
    return tuple(out)


ROLLOUT_CHECKS = ("rollout", "tracking", "assistance", "actuator_saturation")


def _frames(runs: list[list[int]], limit: int = 4) -> str:
    shown = ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs[:limit])
    return shown + (f" and {len(runs) - limit} more" if len(runs) > limit else "")


def rollout_checks(roll: RolloutReport | None, config: ValidationConfig) -> list[Check]:
    """The stepping checks: share tracked without a fall, tracking errors, assistance, torques."""
    r = config.rollout
    if roll is None:
        why = "skipped (--no-rollout / rollout.enabled = false)"
        return [Check(name, True, why, skipped=True) for name in ROLLOUT_CHECKS]
    rs = roll.summary
    parts = [
        f"fell at frame {rs['fall_frame']} ({rs['fall_s']:.3g} s of {rs['duration_s']:.3g} s, "
        f"seen by {rs['fall_check']})"
        if rs["fell"]
        else f"no fall in {rs['duration_s']:.3g} s"
    ]
    if rs["off_track_frames"]:
        parts.append(
            f"off track (root > {r.max_frame_root_error_m:g} m or effectors > "
            f"{r.max_frame_effector_error_m:g} m) at frames {_frames(rs['off_track_frames'])}"
        )
    passed = rs["tracked_fraction"] >= r.min_tracked_fraction
    op = ">=" if passed else "<"
    parts.append(
        f"tracked {rs['tracked_fraction']:.4g} of the clip {op} {r.min_tracked_fraction:g}"
        + (" with root assistance" if rs["assist"] else " without assistance")
    )
    out = [Check("rollout", passed, "; ".join(parts))]
    out.append(
        _limit(
            "tracking",
            [
                ("mean joint error", rs["joint_error_mean_rad"], r.max_joint_error_mean_rad, " rad"),
                ("mean root error", rs["root_error_mean_m"], r.max_root_error_mean_m, " m"),
                ("mean effector error", rs["effector_error_mean_m"], r.max_effector_error_mean_m, " m"),
            ],
        )
    )
    if rs["assist"]:
        check = _limit(
            "assistance",
            [
                ("median force", rs["assist_force_median"], r.max_assist_force_median, " m g"),
                ("peak force", rs["assist_force_peak"], r.max_assist_force_peak, " m g"),
                ("median torque", rs["assist_torque_median"], r.max_assist_torque_median, " m g h"),
                ("peak torque", rs["assist_torque_peak"], r.max_assist_torque_peak, " m g h"),
            ],
        )
        if rs["assist_frames"]:
            worst = ", ".join(
                f"{a}-{b} ({force:.2g} m g, {torque:.2g} m g h)"
                if b > a
                else f"{a} ({force:.2g} m g, {torque:.2g} m g h)"
                for a, b, force, torque in rs["assist_worst"]
            )
            check = Check(
                check.name,
                check.passed,
                f"{check.reason}; over {r.assist_report_fraction:g} "
                f"at frames {_frames(rs['assist_frames'])}; most help at {worst}",
            )
        out.append(check)
    else:
        out.append(Check("assistance", True, "off (rollout.assist = false): the root gets no help", skipped=True))
    check = _limit(
        "actuator_saturation",
        [
            (
                "share of control steps with an actuator at its limit",
                rs["saturated_fraction"],
                r.max_saturated_fraction,
                "",
            )
        ],
    )
    out.append(Check(check.name, check.passed, f"{check.reason} (peak torque ratio {rs['peak_torque_ratio']:.3g})"))
    return out
