"""Quality figures of `retarget run`: every real clip onto both bundled targets.

    .venv/bin/python bench/run_quality.py

Prints, per run: time, foot skate (scaled source -> result) and contact height error, effector
median errors, joint-limit violations, joint jumps the source does not make, and the largest
joint step (rotation transfer's in brackets). Clips from ../shared are skipped when absent.
"""

from __future__ import annotations

import time
from pathlib import Path

from retarget.pipeline import RunOptions, retarget_clip

REPO = Path(__file__).resolve().parents[1]
CLIPS = [
    REPO / "mocap_samples/cmu_01_01_walk.bvh",
    REPO.parent / "shared/mocap/bvh/bandai_walk_6ch.bvh",
    REPO / "tests/data/mixamo_free_lf.bvh",
]
TARGETS = ["humanoid.xml", "mujoco_humanoid.xml"]


def main() -> None:
    for target in TARGETS:
        for clip in CLIPS:
            if not clip.exists():
                print(f"{target:<20} {clip.name:<24} skipped (not found)")
                continue
            started = time.perf_counter()
            s = retarget_clip(clip, RunOptions(target=str(REPO / "skeletons" / target))).summary
            feet = "  ".join(
                f"{side[0]} {f.skate_source_cm_s:.2f}->{f.skate_result_cm_s:.3f} cm/s "
                f"{f.contact_height_error_max_mm:.1f} mm"
                for side, f in s.feet.items()
            )
            errors = " ".join(f"{name} {e.median_mm:.2f}" for name, e in s.effector_error.items())
            print(
                f"{target:<20} {clip.name:<24} {time.perf_counter() - started:5.1f} s  {feet}  median mm: {errors}  "
                f"limit violations {s.joint_limit_violations}  jumps {s.joint_jumps}  largest step "
                f"{s.max_joint_step_rad:.2f} ({s.max_joint_step_transfer_rad:.2f}) rad"
            )


if __name__ == "__main__":
    main()
