"""Feet on the floor, measured on the result's geometry: every shared clip onto both bundled targets.

    .venv/bin/python bench/feet_quality.py [CLIP_NAME_PART ...]

Prints a Markdown table: per clip and target, the tool's figures (`validation.foot_geometry`,
the run summary's "foot_geometry") beside the scaled source's, computed the same way, and which
of issue 13's tolerances the tool misses. Clips that are refused (not humanoids: `JointMapError`)
are listed with the error.
The shared clips (../shared/mocap/bvh) are skipped when absent.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from retarget.errors import RetargetError
from retarget.pipeline import RunOptions, retarget_clip

REPO = Path(__file__).resolve().parents[1]
CLIPS = REPO.parent / "shared" / "mocap" / "bvh"
TARGETS = ("humanoid.xml", "mujoco_humanoid.xml")
#: Issue 13's tolerances: figure, limit, label.
TOLERANCES = (
    ("skid_mean_cm_s", 1.0, "skid mean > 1 cm/s"),
    ("drag_share", 0.005, "drag > 0.5%"),
    ("contact_skid_p95_cm", 2.0, "skid/contact p95 > 2 cm"),
    ("penetration_max_mm", 5.0, "penetration > 5 mm"),
)


def misses(result: dict, hover: dict) -> list[str]:
    """Labels of the tolerances the result misses."""
    out = [label for key, limit, label in TOLERANCES if result[key] > limit]
    if hover["frames"]:
        out.append(f"hover > 1 cm ({hover['frames']} foot-frames, from frame {hover['first_frames'][0]})")
    return out


def pair(result: dict, source: dict, key: str, fmt: str) -> str:
    return f"{format(result[key], fmt)} ({format(source[key], fmt)})"


def main(filters: list[str]) -> None:
    if not CLIPS.is_dir():
        print(f"{CLIPS} not found: nothing to measure")
        return
    print(
        "| clip | target | frames | touching | skid mean cm/s | skid p95 cm/s | drag | skid/contact median cm "
        "| skid/contact p95 cm | penetration mm | tilt p95 deg | hover>1cm | hinge jumps (source still) | misses |"
    )
    print("|" + "---|" * 15)
    for clip in sorted(CLIPS.glob("*.bvh")):
        if filters and not any(f in clip.name for f in filters):
            continue
        for target in TARGETS:
            started = time.perf_counter()
            try:
                summary = retarget_clip(clip, RunOptions(target=str(REPO / "skeletons" / target))).summary
            except RetargetError as exc:
                print(f"| {clip.stem} | {Path(target).stem} | - | {str(exc).splitlines()[0][:70]} |" + " |" * 11)
                break
            g = summary.foot_geometry
            r, s, hover = g.result, g.source, g.hover_over_1cm
            jumps = summary.hinge_jumps
            cells = [
                pair(r, s, "touching_share", ".1%"),
                pair(r, s, "skid_mean_cm_s", ".2f"),
                pair(r, s, "skid_p95_cm_s", ".2f"),
                pair(r, s, "drag_share", ".2%"),
                pair(r, s, "contact_skid_median_cm", ".2f"),
                pair(r, s, "contact_skid_p95_cm", ".2f"),
                pair(r, s, "penetration_max_mm", ".1f"),
                pair(r, s, "tilt_p95_deg", ".1f"),
                f"{hover['share']:.1%}",
                f"{jumps.count} ({jumps.source_still})",
                "; ".join(misses(r, hover)) or "-",
            ]
            print(f"| {clip.stem} | {Path(target).stem} | {summary.frames} | " + " | ".join(cells) + " |", flush=True)
            print(
                f"<!-- {clip.stem} {target}: {time.perf_counter() - started:.1f} s; worst {r['worst_frames'][:3]} -->",
                flush=True,
            )


if __name__ == "__main__":
    main(sys.argv[1:])
