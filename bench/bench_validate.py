"""Speed of `retarget validate` on a 2752-frame walk-like clip (the CMU 01_01 walk's length).

    .venv/bin/python bench/bench_validate.py [--model skeletons/humanoid.xml] [--frames 2752]

Prints clip frames per second of the kinematic and dynamic checks (one core). The clip is
synthetic (root walking at 1.2 m/s, legs and arms swinging); its figures are not a verdict. The
physics rollout (the whole-body tracker) has its own benchmark on real clips:
bench/bench_tracker.py.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco
import numpy as np

from retarget.validation import ValidationConfig, validate
from retarget.validation.kinematic import kinematic_pass
from retarget.validation.prepared import prepare

REPO = Path(__file__).resolve().parents[1]


def walk_like(model: mujoco.MjModel, frames: int, fps: float) -> np.ndarray:
    """Root forward at 1.2 m/s with a bob, hinges named like hips/knees/shoulders swinging."""
    q0 = model.qpos0.copy()
    q0[2] -= kinematic_pass(prepare(model), q0[None]).points[0, :, 2].min()
    t = np.arange(frames) / fps
    phase = 2 * np.pi * 0.9 * t  # 0.9 strides per second
    qpos = np.tile(q0, (frames, 1))
    qpos[:, 0] += 1.2 * t
    qpos[:, 2] += 0.02 * np.cos(2 * phase) - 0.03
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        name = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "").lower()
        sign = 1.0 if "left" in name else -1.0
        amp = 0.0
        if "hip" in name and ("flex" in name or name.startswith("hip_y")):
            amp = 0.4
        elif "knee" in name:
            amp = 0.5
        elif "shoulder" in name:
            amp = 0.3
        lo, hi = model.jnt_range[j] if model.jnt_limited[j] else (-np.inf, np.inf)
        value = amp * sign * np.sin(phase)
        if "knee" in name:
            value = amp * (1 + sign * np.sin(phase)) * (1 if hi > 0 else -1)
        qpos[:, model.jnt_qposadr[j]] = np.clip(q0[model.jnt_qposadr[j]] + value, lo, hi)
    return qpos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default=str(REPO / "skeletons" / "humanoid.xml"))
    parser.add_argument("--frames", type=int, default=2752)
    parser.add_argument("--fps", type=float, default=120.0)
    args = parser.parse_args()
    model = mujoco.MjModel.from_xml_path(args.model)
    qpos = walk_like(model, args.frames, args.fps)
    validate(model, qpos[:50], args.fps, None, ValidationConfig().without_rollout())  # warm up
    report = validate(model, qpos, args.fps, None, ValidationConfig().without_rollout())
    s = report.seconds
    kin_dyn = s["kinematic"] + s["dynamic"]
    print(f"model {Path(args.model).name}: nq={model.nq} nv={model.nv} timestep={model.opt.timestep} s")
    print(f"clip: {args.frames} frames at {args.fps:g} fps (synthetic walk-like)")
    print(f"kinematic checks : {s['kinematic']:.3f} s = {args.frames / s['kinematic']:8.0f} frames/s")
    print(f"dynamic checks   : {s['dynamic']:.3f} s = {args.frames / s['dynamic']:8.0f} frames/s")
    print(f"kinematic+dynamic: {kin_dyn:.3f} s = {args.frames / kin_dyn:8.0f} frames/s (goal >= 1000)")
    print(f"verdict on the synthetic clip: {report.verdict} (failed: {', '.join(report.failed) or 'none'})")


if __name__ == "__main__":
    main()
