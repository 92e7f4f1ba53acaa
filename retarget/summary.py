"""The one-screen summary of a run: timing, contacts, foot skate, effector errors, limits.

The feet's quality is measured on the result's geometry (`validation.foot_geometry`: touching,
skid, penetration, sole tilt, beside the same figures of the scaled source); the per-foot
"skate" figures measured on the run's own contact labels stay as extra information.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np

from .contacts import foot_skate
from .mjcf import KinematicTree, TargetPrep, joint_limit_excess, scalar_joint_columns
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


@dataclass(frozen=True)
class ErrorStats:
    """An effector's position error over the frames it is active [mm]."""

    median_mm: float
    p95_mm: float
    max_mm: float


def error_stats_mm(errors_m: np.ndarray, mask: np.ndarray | None = None) -> ErrorStats:
    """`ErrorStats` of errors [m] (those under `mask` only, when given), rounded to 1 um."""
    values = errors_m if mask is None else errors_m[mask]
    if values.size == 0:
        return ErrorStats(0.0, 0.0, 0.0)
    return ErrorStats(
        median_mm=round(float(np.median(values)) * 1e3, 3),
        p95_mm=round(float(np.percentile(values, 95)) * 1e3, 3),
        max_mm=round(float(values.max()) * 1e3, 3),
    )


@dataclass(frozen=True)
class FootSkate:
    """One foot on the run's own contact labels: contact phases, share of frames in contact,
    skate of the scaled source and of the result while in contact [cm/s], and the largest
    height error of the planted foot body against its planted height [mm]; the result's figures
    over the contact frames where the foot lies flat on its plant (a foot rolling over its toe
    or heel edge keeps that edge, not its body, where it was)."""

    contact_phases: int
    contact_fraction: float
    skate_source_cm_s: float
    skate_result_cm_s: float
    contact_height_error_max_mm: float


@dataclass(frozen=True)
class SupportFrames:
    """How many frames each support state has (`result.Support`)."""

    flight: int
    left: int
    right: int
    double: int


@dataclass(frozen=True)
class FootGeometry:
    """The feet measured on the result's geometry and on the scaled source's joints
    (`validation.foot_geometry`): `FootMeasure.figures` of each, and the result's feet above
    1 cm while the source's touch their floor (`foot_geometry.hover`)."""

    result: Mapping[str, Any]
    source: Mapping[str, Any]
    hover_over_1cm: Mapping[str, Any]


@dataclass(frozen=True)
class HingeJump:
    """One hinge step over JUMP_RAD: frame f -> f+1, joint name, its step and the source's [rad]."""

    frame: int
    joint: str
    step_rad: float
    source_step_rad: float | None


@dataclass(frozen=True)
class HingeJumps:
    """Hinge steps over JUMP_RAD (`foot_geometry.hinge_jumps`): their count, how many happen
    where the source turns less (None without the source), the largest step [rad], the largest few."""

    count: int
    source_still: int | None
    max_rad: float
    largest: tuple[HingeJump, ...] = ()

    @classmethod
    def from_dict(cls, figures: Mapping[str, Any]) -> HingeJumps:
        return cls(
            count=figures["count"],
            source_still=figures["source_still"],
            max_rad=figures["max_rad"],
            largest=tuple(HingeJump(**jump) for jump in figures["largest"]),
        )


@dataclass(frozen=True)
class BalanceSummary:
    """The centre of mass against the support polygon: whether the balance goal was on, the
    stance frames, the share of them whose centre of mass is inside, and the worst margin [mm]."""

    goal: bool
    stance_frames: int
    com_inside_fraction: float
    min_margin_mm: float

    @classmethod
    def of(cls, margin: np.ndarray, goal: bool) -> BalanceSummary:
        """From the (F,) margins [m] of `balance.support_margins` (NaN in flight)."""
        stance = np.isfinite(margin)
        return cls(
            goal=goal,
            stance_frames=int(stance.sum()),
            com_inside_fraction=round(float(np.mean(margin[stance] >= 0.0)), 4) if stance.any() else 1.0,
            min_margin_mm=round(float(margin[stance].min()) * 1e3, 1) if stance.any() else 0.0,
        )


@dataclass(frozen=True)
class RunSummary:
    """The figures of a run (`to_dict` is the JSON document of `retarget run --json`).

    frames, fps [1/s], duration_s: the clip as solved; time_s, frames_per_s: the run's time.
    feet: per foot ("left", "right") its `FootSkate`; support_frames: frames per support state.
    effector_error: per reported effector its `ErrorStats`; solved_fraction: share of frames
    with every active effector within tolerance. joint_limit_violations, joint_limit_worst_excess
    [rad or m]: (frame, joint) entries outside their range. max_joint_step_rad: largest
    frame-to-frame hinge/slide step of the result [rad or m], and of the rotation transfer;
    joint_jumps: steps over JUMP_RAD the source does not make. foot_geometry, hinge_jumps: the
    result's geometry (`validation.foot_geometry`). dropped_reference_frame: a leading reference
    pose was dropped; flat_feet: planted feet rested sole-flat; planted_soles: how planted soles
    were posed ("flat", "as flat as the leg reaches" where an ankle cannot level, or "phase
    mean" of the transferred foot without flat feet); balance: the centre of mass
    against the support polygon. target: what loading did to the target model (None: not known).
    """

    frames: int
    fps: float
    duration_s: float
    time_s: float
    frames_per_s: float
    feet: Mapping[str, FootSkate]
    support_frames: SupportFrames
    effector_error: Mapping[str, ErrorStats]
    solved_fraction: float
    joint_limit_violations: int
    joint_limit_worst_excess: float
    max_joint_step_rad: float
    max_joint_step_transfer_rad: float
    joint_jumps: int
    foot_geometry: FootGeometry
    hinge_jumps: HingeJumps
    dropped_reference_frame: bool
    flat_feet: bool
    planted_soles: str
    balance: BalanceSummary
    target: TargetPrep | None = None

    def to_dict(self) -> dict:
        """The JSON-ready document (the keys of `retarget run --json`, in its order)."""
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self)}
        if self.target is None:
            del out["target"]
        else:
            out["target"] = self.target.describe()
        return out


def _plain(value):
    """Dataclasses as dicts, tuples as lists, mappings of them as dicts (JSON-ready)."""
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def summarise(
    result: RetargetResult,
    tree: KinematicTree,
    plan,
    source_feet: np.ndarray,
    solved,
    qpos_transfer: np.ndarray,
    elapsed_s: float,
    foot_bodies: list[int],
    rest_heights: np.ndarray | None,
    source_steps: np.ndarray,
    *,
    foot_geometry: FootGeometry,
    hinge_jumps: HingeJumps,
    dropped_reference_frame: bool,
    flat_feet: bool,
    planted_soles: str,
    balance: BalanceSummary,
    rolling: np.ndarray | None = None,
) -> RunSummary:
    """The `RunSummary` of a run; source_feet: (F, 2, 3) the scaled source's ankles, world [m];
    source_steps (F-1, C): see `joint_jumps`; rolling: (F, 2) bool, frames where a held foot
    rolls over an edge of its sole (None: none)."""
    frames = result.num_frames
    feet = {}
    for k, name in enumerate(FOOT_NAMES):
        mask = result.contacts[:, k]
        flat = mask & ~rolling[:, k] if rolling is not None else mask
        foot = result.body_pos[:, foot_bodies[k]]
        reference = rest_heights[k] if rest_heights is not None else np.median(foot[flat, 2]) if flat.any() else 0
        height_err = np.abs(foot[flat, 2] - reference) if flat.any() else np.zeros(1)
        feet[name] = FootSkate(
            contact_phases=len(plan.phases[k]),
            contact_fraction=round(float(mask.mean()), 3),
            skate_source_cm_s=round(foot_skate(source_feet[:, k], mask, result.fps) * 100, 3),
            skate_result_cm_s=round(foot_skate(foot, flat, result.fps) * 100, 3),
            contact_height_error_max_mm=round(float(height_err.max()) * 1e3, 3),
        )
    effectors = {}
    for e, name in enumerate(result.effector_names):
        active = result.effector_error[:, e] > 0
        effectors[name] = error_stats_mm(result.effector_error[:, e], active if active.any() else None)
    violations, worst = limit_violations(tree, result.qpos)
    support = {
        name: int(np.count_nonzero(result.support == code))
        for code, name in enumerate(("flight", "left", "right", "double"))
    }
    return RunSummary(
        frames=frames,
        fps=result.fps,
        duration_s=round(frames / result.fps, 3),
        time_s=round(elapsed_s, 3),
        frames_per_s=round(frames / max(elapsed_s, 1e-9), 1),
        feet=feet,
        support_frames=SupportFrames(**support),
        effector_error=effectors,
        solved_fraction=round(float(np.mean(solved.success)), 4),
        joint_limit_violations=violations,
        joint_limit_worst_excess=worst,
        max_joint_step_rad=round(max_joint_step(tree, result.qpos), 4),
        max_joint_step_transfer_rad=round(max_joint_step(tree, qpos_transfer), 4),
        joint_jumps=joint_jumps(tree, result.qpos, source_steps),
        foot_geometry=foot_geometry,
        hinge_jumps=hinge_jumps,
        dropped_reference_frame=dropped_reference_frame,
        flat_feet=flat_feet,
        planted_soles=planted_soles,
        balance=balance,
    )


#: Foot geometry figures shown for the result and the source, with their units.
FOOT_FIGURES = (
    ("touching_share", "touching", "%"),
    ("skid_mean_cm_s", "skid mean", "cm/s"),
    ("skid_p95_cm_s", "skid p95", "cm/s"),
    ("drag_share", "dragging > 20 cm/s", "%"),
    ("contact_skid_median_cm", "skid per contact median", "cm"),
    ("contact_skid_p95_cm", "skid per contact p95", "cm"),
    ("penetration_max_mm", "deepest penetration", "mm"),
    ("tilt_median_deg", "sole tilt planted flat median", "deg"),
    ("tilt_p95_deg", "p95", "deg"),
)


def foot_geometry_summary(result, source) -> FootGeometry:
    """The `FootGeometry` of the result's feet and the source's (two `FootMeasure`)."""
    from .validation.foot_geometry import hover

    return FootGeometry(result=result.figures, source=source.figures, hover_over_1cm=hover(result, source))


def _figure(value: float, unit: str) -> str:
    return f"{value:.1%}" if unit == "%" else f"{value:.2f}"


def format_foot_geometry(geometry: FootGeometry) -> list[str]:
    """Lines of the foot geometry figures: result -> source."""
    result, source = geometry.result, geometry.source
    parts = [
        f"{label} {_figure(result[key], unit)} (source {_figure(source[key], unit)}){'' if unit == '%' else ' ' + unit}"
        for key, label, unit in FOOT_FIGURES
    ]
    lines = [
        "feet on the floor, from the result's geometry (source in brackets): " + "; ".join(parts[:4]),
        "  " + "; ".join(parts[4:]),
    ]
    high = geometry.hover_over_1cm
    lines.append(
        f"  foot more than 1 cm up while the source's foot is on its floor: {high['frames']} foot-frames "
        f"({high['share']:.1%}), highest {high['max_mm']:.1f} mm"
    )
    return lines


def format_summary(summary: RunSummary, written: list[str]) -> str:
    """Human-readable summary (one screen)."""
    lines = [
        f"frames {summary.frames} at {summary.fps:g} fps ({summary.duration_s:.2f} s of motion), "
        f"solved in {summary.time_s:.2f} s ({summary.frames_per_s:.0f} frames/s)",
    ]
    for name, foot in summary.feet.items():
        lines.append(
            f"{name} foot: {foot.contact_phases} contact phases ({foot.contact_fraction:.0%} of frames); "
            f"skate {foot.skate_source_cm_s:.2f} cm/s in the scaled source -> "
            f"{foot.skate_result_cm_s:.3f} cm/s retargeted; height error <= {foot.contact_height_error_max_mm:.1f} mm"
        )
    lines += format_foot_geometry(summary.foot_geometry)
    sup = summary.support_frames
    lines.append(f"support frames: left {sup.left}, right {sup.right}, double {sup.double}, flight {sup.flight}")
    lines.append("effector error [mm]     median      p95      max")
    for name, err in summary.effector_error.items():
        lines.append(f"  {name:<18} {err.median_mm:>8.2f} {err.p95_mm:>8.2f} {err.max_mm:>8.2f}")
    lines.append(f"frames with every effector within tolerance: {summary.solved_fraction:.1%}")
    lines.append(
        f"joint-limit violations: {summary.joint_limit_violations}; largest joint step "
        f"{summary.max_joint_step_rad:.3f} rad (rotation transfer: "
        f"{summary.max_joint_step_transfer_rad:.3f} rad); jumps over {JUMP_RAD} rad the source does "
        f"not make: {summary.joint_jumps}"
    )
    jumps = summary.hinge_jumps
    worst = ", ".join(
        f"{j.joint} {j.step_rad:.2f} rad at frame {j.frame} (source {j.source_step_rad if j.source_step_rad is None else round(j.source_step_rad, 2)})"
        for j in jumps.largest[:3]
    )
    lines.append(
        f"hinge steps over {JUMP_RAD} rad: {jumps.count} "
        f"({jumps.source_still} where the source turns less)" + (f"; largest {worst}" if worst else "")
    )
    balance = summary.balance
    lines.append(
        f"centre of mass over the support polygon in {balance.com_inside_fraction:.1%} of "
        f"{balance.stance_frames} stance frames (worst {balance.min_margin_mm:.0f} mm)"
        + (", balance goal on" if balance.goal else "")
    )
    target = summary.target
    if target is not None and (target.free_joint_added or target.rotated):
        done = []
        if target.free_joint_added:
            done.append(f"added a free joint on {target.root_body!r} (the model has none)")
        if target.rotated:
            how = "detected" if target.detected else "given"
            done.append(f"rest pose up axis {target.up_axis} ({how}): turned upright")
        lines.append("target: " + "; ".join(done))
    for path in written:
        lines.append(f"wrote {path}")
    return "\n".join(lines)
