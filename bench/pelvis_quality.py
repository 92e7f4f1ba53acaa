"""Pelvis tracking and pelvis height jitter of `retarget run`, with the feet, head and hands beside.

    .venv/bin/python bench/pelvis_quality.py [--smooth-pelvis] [--roll-plants] [--warm-start] [--json OUT.json] [--targets humanoid.xml,...] [CLIP_PART ...]
    .venv/bin/python bench/pelvis_quality.py --compare BEFORE.json AFTER.json

Every humanoid clip of ../shared/mocap/bvh onto the bundled humanoid and mujoco_humanoid.xml
(default options, or with the smooth pelvis of `--smooth-pelvis`). Per clip and target, measured on the result:
- pelvis err median / p95 [mm], share of frames over 10 mm: the pelvis effector's error
  against its goal as set, over the frames where a foot is the base (in flight the pelvis is
  the base itself);
- pelvis z acc p95 [m/s^2]: 95th percentile of |second difference| x fps^2 of the height of the
  pelvis body in the result, and of the scaled source's pelvis joint (the lowest joint above
  both feet), the same way;
- the foot figures of the run summary (`foot_geometry`, on the result's geometry): skid mean /
  p95 [cm/s], drag share, skid per contact p95 [cm], penetration [mm], hover share;
- head and hands error median / p95 [mm] (hands: the worse hand);
- hinge jumps: hinge steps over 0.3 rad between frames (the summary's `hinge_jumps`);
- CPU seconds of `retarget_clip` (process time, the machine is shared; the first run of a
  process includes the solver's compile or cache load, so a warm-up run goes first).
--compare prints the before -> after table of two --json files.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from retarget.errors import RetargetError
from retarget.pipeline import RunOptions, load_target, retarget_clip
from retarget.resources import skeleton_path

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "mocap" / "bvh"
TARGETS = ("humanoid.xml", "mujoco_humanoid.xml")
FEET = ("skid_mean_cm_s", "skid_p95_cm_s", "drag_share", "contact_skid_p95_cm", "penetration_max_mm")


def acceleration_p95(track: np.ndarray, fps: float) -> float:
    """95th percentile of the length of the second difference of a track (F,) or (F, k) [m] at
    `fps` (a height, or a horizontal position), in m/s^2."""
    track = np.asarray(track, float).reshape(len(track), -1)
    return (
        float(np.percentile(np.linalg.norm(np.diff(track, 2, axis=0), axis=1) * fps**2, 95)) if len(track) > 2 else 0.0
    )


def source_pelvis(names: list[str], parents: np.ndarray, feet: dict) -> int:
    """The source joint that is the lowest common ancestor of the two feet's joints."""
    chains = []
    for side in ("left", "right"):
        j = names.index(feet[side][0]) if feet.get(side) and feet[side][0] in names else -1
        chain = []
        while j >= 0:
            chain.append(j)
            j = int(parents[j])
        chains.append(chain)
    common = [j for j in chains[0] if j in chains[1]]
    return common[0] if common else 0


def measure(clip: Path, target, options: RunOptions) -> dict:
    started = time.process_time()
    out = retarget_clip(clip, options, target=target)
    seconds = time.process_time() - started
    r, s = out.result, out.summary.to_dict()
    names = list(r.effector_names)
    stance = r.support != 0
    err = r.effector_error[:, names.index("pelvis")][stance] * 1000 if "pelvis" in names else np.zeros(0)
    pelvis_body = list(r.body_names).index(target.target_map.roles["pelvis"])
    src = source_pelvis(list(r.source_names), r.source_parents, r.info.get("source_foot_joints") or {})
    feet = s["foot_geometry"]["result"]
    errors = s["effector_error"]
    hands = [h for h in ("left_hand", "right_hand") if h in errors]
    row = {
        "frames": int(r.num_frames),
        "fps": float(r.fps),
        "cpu_s": seconds,
        "pelvis_median_mm": float(np.median(err)) if err.size else 0.0,
        "pelvis_p95_mm": float(np.percentile(err, 95)) if err.size else 0.0,
        "pelvis_over_10mm": float(np.mean(err > 10)) if err.size else 0.0,
        "acc_result": acceleration_p95(r.body_pos[:, pelvis_body, 2], r.fps),
        "acc_source": acceleration_p95(r.source_pos[:, src, 2], r.fps),
        "acc_xy_result": acceleration_p95(r.body_pos[:, pelvis_body, :2], r.fps),
        "acc_xy_source": acceleration_p95(r.source_pos[:, src, :2], r.fps),
        **{k: float(feet[k]) for k in FEET},
        "hover_share": float(s["foot_geometry"]["hover_over_1cm"]["share"]),
        "head_median_mm": float(errors["head"]["median_mm"]) if "head" in errors else 0.0,
        "head_p95_mm": float(errors["head"]["p95_mm"]) if "head" in errors else 0.0,
        "hand_median_mm": max((float(errors[h]["median_mm"]) for h in hands), default=0.0),
        "hand_p95_mm": max((float(errors[h]["p95_mm"]) for h in hands), default=0.0),
        "hinge_jumps": int(s["hinge_jumps"]["count"]),
        "joint_jumps": int(s["joint_jumps"]),
    }
    return row


COLUMNS = (
    ("pelvis err med/p95 mm", ("pelvis_median_mm", "pelvis_p95_mm"), ".1f"),
    ("pelvis > 10 mm", ("pelvis_over_10mm",), ".1%"),
    ("pelvis z acc p95 m/s^2", ("acc_result",), ".0f"),
    ("pelvis xy acc p95 m/s^2 (source)", ("acc_xy_result", "acc_xy_source"), ".0f"),
    ("skid mean/p95 cm/s", ("skid_mean_cm_s", "skid_p95_cm_s"), ".2f"),
    ("drag", ("drag_share",), ".2%"),
    ("contact skid p95 cm", ("contact_skid_p95_cm",), ".2f"),
    ("pen mm", ("penetration_max_mm",), ".1f"),
    ("hover", ("hover_share",), ".1%"),
    ("head med/p95 mm", ("head_median_mm", "head_p95_mm"), ".0f"),
    ("hand med/p95 mm", ("hand_median_mm", "hand_p95_mm"), ".0f"),
    ("hinge jumps", ("hinge_jumps",), "d"),
    ("CPU s", ("cpu_s",), ".1f"),
)


def cell(row: dict, keys: tuple[str, ...], fmt: str) -> str:
    return " / ".join(format(row[k], fmt) for k in keys)


def compare(before_path: str, after_path: str) -> None:
    before, after = json.loads(Path(before_path).read_text()), json.loads(Path(after_path).read_text())
    print("| clip | target | source z acc p95 | " + " | ".join(c[0] for c in COLUMNS) + " |")
    print("|" + "---|" * (3 + len(COLUMNS)))
    for key, b in before.items():
        a = after.get(key)
        if a is None or "error" in b or "error" in a:
            continue
        clip, target = key.split("|")
        cells = [
            f"{cell(b, keys, fmt)} -> {cell(a, keys, fmt)}" if all(k in b for k in keys) else cell(a, keys, fmt)
            for _, keys, fmt in COLUMNS
        ]
        print(f"| {clip} | {target} | {b['acc_source']:.0f} | " + " | ".join(cells) + " |")
    ok = [k for k in before if k in after and "error" not in before[k] and "error" not in after[k]]
    cpu_b, cpu_a = sum(before[k]["cpu_s"] for k in ok), sum(after[k]["cpu_s"] for k in ok)
    print(f"\nCPU over {len(ok)} runs: {cpu_b:.1f} s -> {cpu_a:.1f} s ({cpu_a / max(cpu_b, 1e-9):.2f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("clips", nargs="*", help="substrings of clip names (default: all)")
    parser.add_argument("--json", help="write the rows to this file as well")
    parser.add_argument("--targets", default=",".join(TARGETS))
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    parser.add_argument("--smooth-pelvis", action="store_true", help="run with options.smooth_pelvis")
    parser.add_argument("--roll-plants", action="store_true", help="run with options.roll_planted_feet")
    parser.add_argument(
        "--warm-start",
        action="store_true",
        help="solve each frame from the previous frame's solution (solver.warm_start)",
    )
    args = parser.parse_args()
    if args.compare:
        compare(*args.compare)
        return
    options = RunOptions(smooth_pelvis=args.smooth_pelvis, roll_planted_feet=args.roll_plants)
    if args.warm_start:
        options = replace(options, solver=replace(options.solver, warm_start=True))
    clips = [c for c in sorted(SHARED.glob("*.bvh")) if not args.clips or any(p in c.name for p in args.clips)]
    rows: dict[str, dict] = {}
    if clips:  # warm-up: the solver's compile or cache load is not any clip's time
        measure(clips[0], load_target(skeleton_path(args.targets.split(",")[0])), options)
    for name in args.targets.split(","):
        target = load_target(skeleton_path(name))
        for clip in clips:
            try:
                row = measure(clip, target, options)
            except RetargetError as exc:
                row = {"error": str(exc).splitlines()[0]}
            rows[f"{clip.stem}|{Path(name).stem}"] = row
            shown = row.get("error") or " | ".join(cell(row, keys, fmt) for _, keys, fmt in COLUMNS)
            print(f"| {clip.stem} | {Path(name).stem} | {row.get('acc_source', 0):.0f} | {shown} |", flush=True)
            if args.json:
                Path(args.json).write_text(json.dumps(rows, indent=1))
    if not clips:
        print(f"no clips under {SHARED}", file=sys.stderr)


if __name__ == "__main__":
    main()
