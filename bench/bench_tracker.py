"""The stepping check's whole-body tracker on real clips: share tracked, help needed, speed.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_tracker.py [--result /tmp/x.npz] [--clips DIR]

--result: the bundled sample retargeted onto the bundled humanoid (`retarget run -o /tmp/x.npz`;
made here when the file is missing). --clips: the walking clips of ../shared/mocap/bvh/ (those
that map onto the bundled humanoid today are retargeted with default options; the others are
listed as skipped). For each clip: the rollout without assistance (share of the clip tracked,
fall frame and the check that saw it, mean joint and root errors) and, when it tracks less than
95 %, the rollout with root assistance (the help it needed, median and peak as fractions of body
weight, and the frames). Beside them, what the reference itself asks (from the result, not the
rollout): the dynamic check's root residual (median / p95, m g) and share of frames over a torque
limit, and how often a foot the result does not mark planted still touches the floor (its lowest
point within 5 mm of it) and how fast that point then slides (median, m/s): the floor's
friction holds a touching foot, so a swing foot dragged along the floor catches in the
simulation whatever the tracker does. Then the per-step cost (MuJoCo step, QP build, QP solve) against a bare
`mj_step` loop of the same model, and the speed against real time. Run on one core: the env
variable keeps OpenBLAS to one thread (set here before numpy loads when it is not set).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from retarget.errors import RetargetError  # noqa: E402
from retarget.pipeline import RunOptions, retarget_clip  # noqa: E402
from retarget.resources import sample_path  # noqa: E402
from retarget.result import load_npz, save_npz  # noqa: E402
from retarget.validation import ValidationConfig, validate_result  # noqa: E402
from retarget.validation.kinematic import kinematic_pass  # noqa: E402
from retarget.validation.prepared import prepare  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
WALKS = ("bandai_walk_6ch.bvh", "lafan_names_metres_momask_template.bvh", "smpl_smpl2bvh_names_momask.bvh",
         "root_above_pelvis_walkcircle_sst.bvh", "xsens_100style_deg0to360_camdm.bvh")


def _frames(runs, limit=3) -> str:
    shown = ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs[:limit])
    return shown + (f" +{len(runs) - limit} runs" if len(runs) > limit else "")


SKIM_M = 0.005  # a swing foot's lowest point this close to the floor touches it


def swing_drag(result) -> tuple[float, float]:
    """Share of non-planted foot-frames whose lowest point is within SKIM_M of the floor, and the
    median horizontal speed [m/s] of that (material) point to the next frame."""
    model = mujoco.MjModel.from_xml_path(str(REPO / "skeletons" / "humanoid.xml"))
    prep = prepare(model)
    points = kinematic_pass(prep, result.qpos).points  # (F, P, 3) world [m]
    f = points.shape[0]
    touching, speeds, swing_frames = 0, [], 0
    for side in (0, 1):
        idx = np.flatnonzero(prep.point_side == side)
        low = idx[np.argmin(points[:-1, idx, 2], axis=1)]
        rows = np.arange(f - 1)
        swing = ~np.asarray(result.contacts[:-1, side], bool)
        skim = swing & (points[rows, low, 2] < SKIM_M)
        step = points[rows + 1, low, :2] - points[rows, low, :2]
        speeds.append(np.linalg.norm(step, axis=1)[skim] * result.fps)
        touching += int(skim.sum())
        swing_frames += int(swing.sum())
    speed = np.concatenate(speeds)
    return touching / max(swing_frames, 1), float(np.median(speed)) if speed.size else 0.0


def track(name: str, result) -> dict:
    report, _ = validate_result(result, None, ValidationConfig())
    row = {"clip": name, "frames": result.num_frames, "duration_s": (result.num_frames - 1) / result.fps,
           "free": report.rollout.summary, "verdict": report.verdict, "failed": report.failed,
           "dynamic": report.dynamic.summary, "drag": swing_drag(result)}
    if report.rollout.summary["tracked_fraction"] < 0.95:
        assisted, _ = validate_result(result, None, ValidationConfig().with_assist())
        row["assisted"] = assisted.rollout.summary
    return row


def bare_step_us(model_path: str, steps: int = 5000) -> float:
    """us per mj_step of the model standing in its rest pose on its own servos (feet on the floor)."""
    model = mujoco.MjModel.from_xml_path(model_path)
    data = mujoco.MjData(model)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--result", type=Path, default=Path("/tmp/x.npz"))
    parser.add_argument("--clips", type=Path, default=REPO.parent / "shared" / "mocap" / "bvh")
    parser.add_argument("--no-walks", action="store_true", help="only the bundled sample")
    args = parser.parse_args()

    if not args.result.is_file():
        print(f"making {args.result} (retarget run of the bundled sample)...")
        save_npz(args.result, retarget_clip(sample_path(), RunOptions()).result)
    rows = [track("bundled sample (CMU 01_01)", load_npz(args.result))]
    skipped = []
    if not args.no_walks and args.clips.is_dir():
        for name in WALKS:
            path = args.clips / name
            if not path.is_file():
                skipped.append((name, "not present"))
                continue
            try:
                result = retarget_clip(path, RunOptions()).result
            except RetargetError as exc:
                skipped.append((name, str(exc).splitlines()[0][:90]))
                continue
            rows.append(track(name, result))

    print("\n| clip | frames | s | tracked, no help | fall (frame, check) | joint err rad | root err m "
          "| with help: tracked | help median / peak m g | frames needing > 0.05 m g | wall s | x real time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = r["free"]
        fall = f"{f['fall_frame']}, {f['fall_check']}" if f["fell"] else "none"
        a = r.get("assisted")
        helped = (f"{a['tracked_fraction']:.1%} | {a['assist_force_median']:.3f} / {a['assist_force_peak']:.2f} | "
                  f"{_frames(a['assist_frames'])}") if a else "- | - | -"
        print(f"| {r['clip']} | {r['frames']} | {r['duration_s']:.1f} | {f['tracked_fraction']:.1%} | {fall} "
              f"| {f['joint_error_mean_rad']:.3f} | {f['root_error_mean_m']:.3f} | {helped} "
              f"| {f['wall_s']:.1f} | {f['real_time_factor']:.2f} |")
    print("\nwhat the reference asks (dynamic check; swing feet on the floor):")
    print("| clip | root residual median / p95 m g | frames over a torque limit | worst joint (x limit) "
          f"| swing foot-frames within {SKIM_M * 1e3:g} mm of the floor | their sliding speed median m/s |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        d = r["dynamic"]
        share, speed = r["drag"]
        print(f"| {r['clip']} | {d['residual_force_median']:.3f} / {d['residual_force_p95']:.2f} "
              f"| {d['torque_over_fraction']:.1%} | {d['worst_joint']} ({d['worst_joint_ratio']:.1f}) "
              f"| {share:.0%} | {speed:.2f} |")
    for name, why in skipped:
        print(f"skipped {name}: {why}")

    # per-step cost on the run that simulated the most steps (the assisted one runs to the end)
    runs = [r.get("assisted") or r["free"] for r in rows]
    longest = max(runs, key=lambda s: s["steps"])
    bare = bare_step_us(str(REPO / "skeletons" / "humanoid.xml"))
    print(f"\nper physics step ({longest['steps']} steps of {longest['timestep_s'] * 1e3:g} ms, bundled humanoid):")
    for label, key in (("MuJoCo mj_step1 + mj_step2", "us_per_step_mujoco"), ("QP build", "us_per_step_qp_build"),
                       ("QP solve (daqp)", "us_per_step_qp_solve"), ("whole control loop", "us_per_step")):
        print(f"  {label:28} {longest[key]:7.1f} us")
    print(f"  {'bare mj_step loop':28} {bare:7.1f} us")
    print(f"  real time: {longest['timestep_s'] * 1e6:.0f} us of simulated time per step -> "
          f"{longest['real_time_factor']:.2f}x real time")


if __name__ == "__main__":
    main()
