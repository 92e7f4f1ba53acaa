"""The one-screen summary of a run: timing, contacts, foot skate, effector errors, limits.

The feet's quality is measured on the result's geometry (`validation.foot_geometry`: touching,
skid, penetration, sole tilt, beside the same figures of the scaled source); the per-foot
"skate" figures measured on the run's own contact labels stay as extra information.
"""

from __future__ import annotations

import numpy as np

from .contacts import foot_skate
from .mjcf import KinematicTree, joint_limit_excess, scalar_joint_columns
from .result import RetargetResult

FOOT_NAMES = ("left", "right")


def limit_violations(tree: KinematicTree, qpos: np.ndarray, tol: float = 1e-9) -> tuple[int, float]:
    """Count of (frame, joint) entries outside their range, and the largest excess [rad or m]."""
    excess = joint_limit_excess(tree, qpos)
    return int(np.count_nonzero(excess > tol)), float(excess.max(initial=0.0))


def max_joint_step(tree: KinematicTree, qpos: np.ndarray) -> float:
    """Largest frame-to-frame change of a hinge/slide joint [rad or m]."""
    cols, _ = scalar_joint_columns(tree)
    if qpos.shape[0] < 2 or cols.size == 0:
        return 0.0
    return float(np.abs(np.diff(qpos[:, cols], axis=0)).max())


#: A joint jumps when it moves more than this between two frames [rad] (issue 4's criterion).
JUMP_RAD = 0.3


def joint_jumps(tree: KinematicTree, qpos: np.ndarray, source: np.ndarray) -> int:
    """(frame, joint) steps of hinge/slide joints above JUMP_RAD that the source's own motion
    (`coherence.source_steps`, (F-1, C)) does not make there too."""
    cols, _ = scalar_joint_columns(tree)
    if qpos.shape[0] < 2 or cols.size == 0:
        return 0
    steps = np.abs(np.diff(qpos[:, cols], axis=0))
    return int(np.count_nonzero((steps > JUMP_RAD) & (steps > source + 1e-9)))


def error_stats_mm(errors_m: np.ndarray, mask: np.ndarray | None = None) -> dict:
    values = errors_m if mask is None else errors_m[mask]
    if values.size == 0:
        return {"median_mm": 0.0, "p95_mm": 0.0, "max_mm": 0.0}
    return {"median_mm": round(float(np.median(values)) * 1e3, 3),
            "p95_mm": round(float(np.percentile(values, 95)) * 1e3, 3),
            "max_mm": round(float(values.max()) * 1e3, 3)}


def summarise(result: RetargetResult, tree: KinematicTree, plan, source_feet: np.ndarray, solved,
              qpos_transfer: np.ndarray, elapsed_s: float, foot_bodies: list[int],
              rest_heights: np.ndarray | None, source_steps: np.ndarray) -> dict:
    """Summary figures of a run (JSON-ready); source_steps (F-1, C): see `joint_jumps`."""
    frames = result.num_frames
    feet = {}
    for k, name in enumerate(FOOT_NAMES):
        mask = result.contacts[:, k]
        foot = result.body_pos[:, foot_bodies[k]]
        reference = rest_heights[k] if rest_heights is not None else np.median(foot[mask, 2]) if mask.any() else 0
        height_err = np.abs(foot[mask, 2] - reference) if mask.any() else np.zeros(1)
        feet[name] = {
            "contact_phases": len(plan.phases[k]),
            "contact_fraction": round(float(mask.mean()), 3),
            "skate_source_cm_s": round(foot_skate(source_feet[:, k], mask, result.fps) * 100, 3),
            "skate_result_cm_s": round(foot_skate(foot, mask, result.fps) * 100, 3),
            "contact_height_error_max_mm": round(float(height_err.max()) * 1e3, 3),
        }
    effectors = {}
    for e, name in enumerate(result.effector_names):
        active = result.effector_error[:, e] > 0
        effectors[name] = error_stats_mm(result.effector_error[:, e], active if active.any() else None)
    violations, worst = limit_violations(tree, result.qpos)
    return {
        "frames": frames,
        "fps": result.fps,
        "duration_s": round(frames / result.fps, 3),
        "time_s": round(elapsed_s, 3),
        "frames_per_s": round(frames / max(elapsed_s, 1e-9), 1),
        "feet": feet,
        "support_frames": {name: int(np.count_nonzero(result.support == code))
                           for code, name in enumerate(("flight", "left", "right", "double"))},
        "effector_error": effectors,
        "solved_fraction": round(float(np.mean(solved.success)), 4),
        "joint_limit_violations": violations,
        "joint_limit_worst_excess": worst,
        "max_joint_step_rad": round(max_joint_step(tree, result.qpos), 4),
        "max_joint_step_transfer_rad": round(max_joint_step(tree, qpos_transfer), 4),
        "joint_jumps": joint_jumps(tree, result.qpos, source_steps),
    }


#: Foot geometry figures shown for the result and the source, with their units.
FOOT_FIGURES = (("touching_share", "touching", "%"), ("skid_mean_cm_s", "skid mean", "cm/s"),
                ("skid_p95_cm_s", "skid p95", "cm/s"), ("drag_share", "dragging > 20 cm/s", "%"),
                ("contact_skid_median_cm", "skid per contact median", "cm"),
                ("contact_skid_p95_cm", "skid per contact p95", "cm"),
                ("penetration_max_mm", "deepest penetration", "mm"),
                ("tilt_median_deg", "sole tilt planted flat median", "deg"), ("tilt_p95_deg", "p95", "deg"))


def foot_geometry_summary(result, source) -> dict:
    """JSON-ready figures of the result's feet and the source's (two `FootMeasure`), and the
    result's feet above 1 cm while the source's touch its floor (`foot_geometry.hover`)."""
    from .validation.foot_geometry import hover

    return {"result": result.figures, "source": source.figures, "hover_over_1cm": hover(result, source)}


def _figure(value: float, unit: str) -> str:
    return f"{value:.1%}" if unit == "%" else f"{value:.2f}"


def format_foot_geometry(geometry: dict) -> list[str]:
    """Lines of the foot geometry figures: result -> source."""
    result, source = geometry["result"], geometry["source"]
    parts = [f"{label} {_figure(result[key], unit)} (source {_figure(source[key], unit)}){'' if unit == '%' else ' ' + unit}"
             for key, label, unit in FOOT_FIGURES]
    lines = ["feet on the floor, from the result's geometry (source in brackets): " + "; ".join(parts[:4]),
             "  " + "; ".join(parts[4:])]
    high = geometry["hover_over_1cm"]
    lines.append(f"  foot more than 1 cm up while the source's foot is on its floor: {high['frames']} foot-frames "
                 f"({high['share']:.1%}), highest {high['max_mm']:.1f} mm")
    return lines


def format_summary(summary: dict, written: list[str]) -> str:
    """Human-readable summary (one screen)."""
    lines = [
        f"frames {summary['frames']} at {summary['fps']:g} fps ({summary['duration_s']:.2f} s of motion), "
        f"solved in {summary['time_s']:.2f} s ({summary['frames_per_s']:.0f} frames/s)",
    ]
    for name, foot in summary["feet"].items():
        lines.append(
            f"{name} foot: {foot['contact_phases']} contact phases ({foot['contact_fraction']:.0%} of frames); "
            f"skate {foot['skate_source_cm_s']:.2f} cm/s in the scaled source -> "
            f"{foot['skate_result_cm_s']:.3f} cm/s retargeted; height error <= {foot['contact_height_error_max_mm']:.1f} mm"
        )
    if "foot_geometry" in summary:
        lines += format_foot_geometry(summary["foot_geometry"])
    sup = summary["support_frames"]
    lines.append(f"support frames: left {sup['left']}, right {sup['right']}, double {sup['double']}, "
                 f"flight {sup['flight']}")
    lines.append("effector error [mm]     median      p95      max")
    for name, err in summary["effector_error"].items():
        lines.append(f"  {name:<18} {err['median_mm']:>8.2f} {err['p95_mm']:>8.2f} {err['max_mm']:>8.2f}")
    lines.append(f"frames with every effector within tolerance: {summary['solved_fraction']:.1%}")
    lines.append(f"joint-limit violations: {summary['joint_limit_violations']}; largest joint step "
                 f"{summary['max_joint_step_rad']:.3f} rad (rotation transfer: "
                 f"{summary['max_joint_step_transfer_rad']:.3f} rad); jumps over {JUMP_RAD} rad the source does "
                 f"not make: {summary['joint_jumps']}")
    jumps = summary.get("hinge_jumps")
    if jumps:
        worst = ", ".join(f"{j['joint']} {j['step_rad']:.2f} rad at frame {j['frame']} (source {j['source_step_rad'] if j['source_step_rad'] is None else round(j['source_step_rad'], 2)})"
                          for j in jumps["largest"][:3])
        lines.append(f"hinge steps over {jumps.get('threshold_rad', JUMP_RAD)} rad: {jumps['count']} "
                     f"({jumps['source_still']} where the source turns less)" + (f"; largest {worst}" if worst else ""))
    balance = summary.get("balance")
    if balance:
        lines.append(f"centre of mass over the support polygon in {balance['com_inside_fraction']:.1%} of "
                     f"{balance['stance_frames']} stance frames (worst {balance['min_margin_mm']:.0f} mm)"
                     + (", balance goal on" if balance["goal"] else ""))
    target = summary.get("target")
    if target and (target["free_joint_added"] or target["rotated_upright"]):
        done = []
        if target["free_joint_added"]:
            done.append(f"added a free joint on {target['root_body']!r} (the model has none)")
        if target["rotated_upright"]:
            how = "detected" if target["up_detected"] else "given"
            done.append(f"rest pose up axis {target['up_axis']} ({how}): turned upright")
        lines.append("target: " + "; ".join(done))
    for path in written:
        lines.append(f"wrote {path}")
    return "\n".join(lines)
