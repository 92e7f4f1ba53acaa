"""The dynamic balance goal (`RunOptions.dynamic_balance`) on real clips: the reference's
zero-moment point against its support, the feet figures and the effector errors, without and
with the goal.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/dynamic_balance.py [--models humanoid,g1]
        [--clips bandai_walk_6ch.bvh,...] [--dir ../shared/mocap/bvh]

The ZMP figure is bench_tracker's (`zmp_outside_support`: the point-mass ZMP with the
tracker's 0.15 s derivatives and with 0.5 s ones, against the hull of the result's foot points
within 5 mm of the floor; median distance outside and share beyond 2 cm), measured on the
result. Feet: the summary's `foot_geometry` of the result (skid mean and p95 [cm/s], deepest
penetration [mm]). Effectors: the summary's median error of pelvis, head and hands [mm], against
the source's goals (the goal's shift is part of the error).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from bench_tracker import REPO, _model, zmp_outside_support  # noqa: E402
from robot_models import robot_path  # noqa: E402

from retarget.pipeline import RunOptions, retarget_clip  # noqa: E402
from retarget.resources import sample_path  # noqa: E402
from retarget.validation.kinematic import kinematic_pass  # noqa: E402
from retarget.validation.targets import centre_of_mass  # noqa: E402

CLIPS = (
    "sample",
    "bandai_walk_6ch.bvh",
    "lafan_names_metres_momask_template.bvh",
    "root_above_pelvis_walkcircle_sst.bvh",
)


def row(path: Path, target: str | None, dynamic: bool) -> str:
    started = time.perf_counter()
    out = retarget_clip(path, RunOptions(target=target, dynamic_balance=dynamic))
    seconds = time.perf_counter() - started
    result, summary = out.result, out.summary
    model, prep = _model(result)
    kp = kinematic_pass(prep, result.qpos)
    com = centre_of_mass(model, kp.xpos, kp.xmat)
    zmp = [zmp_outside_support(prep, kp, com, result.fps, window) for window in (0.15, 0.5)]
    feet = summary.foot_geometry.result
    errors = summary.effector_error
    upper = " / ".join(
        f"{errors[n].median_mm:.0f}" for n in ("pelvis", "head", "left_hand", "right_hand") if n in errors
    )
    return (
        f"| {'on' if dynamic else 'off'} | {zmp[0][0]:.3f} / {zmp[0][1]:.0%} | {zmp[1][0]:.3f} / {zmp[1][1]:.0%} "
        f"| {feet['skid_mean_cm_s']:.2f} / {feet['skid_p95_cm_s']:.1f} | {feet['penetration_max_mm']:.1f} "
        f"| {upper} | {seconds:.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--models", default="humanoid,g1")
    parser.add_argument("--clips", default=",".join(CLIPS), help="file names of --dir, or 'sample'")
    parser.add_argument("--dir", type=Path, default=REPO.parent / "shared" / "mocap" / "bvh")
    args = parser.parse_args()
    print(
        "| model: clip | dynamic balance | ZMP outside, median m / share > 2 cm (0.15 s) | same (0.5 s) "
        "| feet skid mean / p95 cm/s | deepest penetration mm | median error pelvis / head / hands mm | run s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for model in args.models.split(","):
        target = None if model == "humanoid" else robot_path(model)
        if model != "humanoid" and target is None:
            print(f"skipped {model}: not installed")
            continue
        for clip in args.clips.split(","):
            path = sample_path() if clip == "sample" else args.dir / clip
            if not path.is_file():
                print(f"skipped {clip}: not present")
                continue
            for dynamic in (False, True):
                print(f"| {model}: {clip} {row(path, None if target is None else str(target), dynamic)}", flush=True)


if __name__ == "__main__":
    main()
