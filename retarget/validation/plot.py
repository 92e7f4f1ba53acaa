"""One PNG per clip: foot heights with contact phases, penetration, residual force, tracking.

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
    fig, axes = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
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
            ax.axvline(t[report.rollout.tracked_frames], color="r", lw=1, label="fall")
        ax.legend(loc="upper right", fontsize=7)
    else:
        ax.text(0.5, 0.5, "rollout skipped", transform=ax.transAxes, ha="center")
    ax.set_ylabel("tracking error")
    ax.set_xlabel("time [s]")
    failed = ", ".join(report.failed) or "none"
    fig.suptitle(f"{title}  verdict: {report.verdict} (failed: {failed})".strip(), fontsize=10)
    fig.tight_layout()
    try:
        atomic_write(path, lambda stream: fig.savefig(stream, dpi=100, format="png"))
    finally:
        plt.close(fig)
    return path
