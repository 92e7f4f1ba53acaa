"""One PNG per clip: foot heights with contact phases, penetration, residual force, and the
physics rollout against its reference: tracking errors, root height, a few joints, floor contact
forces, assistance and torque ratio.

matplotlib is an optional extra (`pip install retarget[plot]`), imported only here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..errors import RetargetError
from .report import ValidationReport


def require_matplotlib():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RetargetError("--plot needs matplotlib: pip install retarget[plot]") from None
    return plt


def _shade(ax, t: np.ndarray, mask: np.ndarray, color: str, label: str) -> None:
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color=color, alpha=0.15, lw=0, label=label if k == 0 else None)


def plot_report(report: ValidationReport, path: str | Path, title: str = "") -> Path:
    """Write the report's figure to `path` (PNG, atomically); returns the path written."""
    plt = require_matplotlib()
    path = Path(path)
    kin = report.kinematic
    t = np.arange(report.frames) / report.fps
    roll = report.rollout
    fig, axes = plt.subplots(4 if roll is None else 8, 1, figsize=(11, 10 if roll is None else 19), sharex=True)
    ax = axes[0]
    for side, (name, color) in enumerate(zip(report.feet, ("tab:blue", "tab:orange"))):
        ax.plot(t, kin.foot_height_m[:, side] * 100, color=color, lw=1, label=f"{name} lowest point")
        _shade(ax, t, kin.contacts[:, side], color, f"{name} planted")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_ylabel("height [cm]")
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax = axes[1]
    ax.plot(t, kin.penetration_m * 100, lw=1, label="floor")
    ax.plot(t, kin.self_penetration_m * 100, lw=1, label="self")
    ax.set_ylabel("penetration [cm]")
    ax.legend(loc="upper right", fontsize=7)
    ax = axes[2]
    if report.dynamic is not None:
        ax.plot(t, report.dynamic.residual_force_raw, lw=0.8, color="0.6", label="root force, no contact support")
        ax.plot(t, report.dynamic.residual_force, lw=1, label="root force after support")
        ax.plot(t, report.dynamic.residual_torque, lw=1, label="root torque after support")
    ax.set_ylabel("residual [m g, m g h]")
    ax.legend(loc="upper right", fontsize=7)
    ax = axes[3]
    if report.rollout is not None:
        s = len(report.rollout.joint_error_rad)
        ax.plot(t[:s], report.rollout.joint_error_rad, lw=1, label="mean joint error [rad]")
        ax.plot(t[:s], report.rollout.root_error_m, lw=1, label="root position error [m]")
        if report.rollout.fell:
            ax.axvline(t[report.rollout.summary["fall_frame"]], color="r", lw=1, label="fall")
        ax.legend(loc="upper right", fontsize=7)
    else:
        ax.text(0.5, 0.5, "rollout skipped", transform=ax.transAxes, ha="center")
    ax.set_ylabel("tracking error")
    if roll is not None:
        _rollout_panels(axes[4:], t, roll, report)
    axes[-1].set_xlabel("time [s]")
    failed = ", ".join(report.failed) or "none"
    fig.suptitle(f"{title}  verdict: {report.verdict} (failed: {failed})".strip(), fontsize=10)
    fig.tight_layout()
    try:
        atomic_write(path, lambda stream: fig.savefig(stream, dpi=100, format="png"))
    finally:
        plt.close(fig)
    return path


def _rollout_panels(axes, t: np.ndarray, roll, report: ValidationReport) -> None:
    """Reference (dashed) against simulation (solid) over the frames simulated."""
    s = len(roll.root_height_m)
    ts = t[:s]
    fall = t[roll.summary["fall_frame"]] if roll.fell else None
    ax = axes[0]
    ax.plot(ts, roll.root_height_ref_m, "k--", lw=1, label="reference")
    ax.plot(ts, roll.root_height_m, lw=1, label="simulation")
    _shade(ax, ts, ~roll.on_track, "red", "off track")
    ax.set_ylabel("root height [m]")
    ax = axes[1]
    for k, name in enumerate(roll.plot_joints):
        (line,) = ax.plot(ts, roll.plot_joint_sim[:, k], lw=1, label=name)
        ax.plot(ts, roll.plot_joint_ref[:, k], "--", lw=0.8, color=line.get_color())
    ax.set_ylabel("joint angle [rad]\n(dashed: reference)")
    ax = axes[2]
    weight = report.dynamic.summary["body_weight_n"] if report.dynamic is not None else 1.0
    ax.plot(ts, roll.contact_force_n / weight, lw=1, label="simulated floor force")
    ax.plot(ts, roll.planned_force_n / weight, lw=0.8, ls="--", label="planned by the QP")
    for side, color in zip((0, 1), ("tab:blue", "tab:orange")):
        _shade(ax, ts, roll.contacts[:, side], color, f"{report.feet[side]} touches")
    ax.set_ylabel("normal force [m g]")
    ax = axes[3]
    ax.plot(ts, roll.assist_force, lw=1, label="assistance force [m g]")
    ax.plot(ts, roll.assist_torque, lw=1, label="assistance torque [m g h]")
    ax.plot(ts, roll.torque_ratio, lw=0.8, color="0.5", label="peak torque / limit")
    ax.set_ylabel("help, torque ratio")
    for ax in axes:
        if fall is not None:
            ax.axvline(fall, color="r", lw=1, label=f"fall ({roll.summary['fall_check']})")
        ax.legend(loc="upper right", fontsize=7, ncol=2)
