"""Benchmark: CCD solver vs mink (differential IK, daqp) on the bundled humanoid, one core.

    .venv/bin/python bench/bench_solver.py [--frames N] [--mink-frames M] [--fps 60] [--seed 0]

A smooth random joint trajectory inside the joint limits (sum of low-frequency sinusoids per
joint, free root translating and turning) is pushed through forward kinematics to get reachable
targets for 5 effectors (toes, hand sites, head site: position only). Both solvers start from
a neutral pose (rest, pulled 5% inside the limits) with the true root, warm-start from the previous frame and stop per frame at
1 mm (mink: iterating solve_ik + integrate up to an iteration cap; the pelvis is pinned with a
stiff FrameTask). The first CCD call (numba compile or cache load) is timed separately.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ["NUMBA_NUM_THREADS"] = "1"
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

EFFECTOR_SITES = ("left_toe", "right_toe", "left_hand_site", "right_hand_site", "head_site")
TOL_M = 1e-3


def pin_one_core() -> int:
    core = sorted(os.sched_getaffinity(0))[-1]
    os.sched_setaffinity(0, {core})
    return core


def trajectory(tree, frames: int, fps: float, seed: int) -> np.ndarray:
    """(F, nq) smooth qpos inside the limits: per joint the mean of 3 sinusoids, 0.05-0.5 Hz,
    around a random centre in the middle 40% of the range, reaching up to 90% of the way to the
    nearer limit."""
    from scipy.spatial.transform import Rotation

    from retarget.mjcf import FREE, HINGE

    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    q = np.tile(tree.qpos0, (frames, 1))
    for j, jtype in enumerate(tree.jnt_type):
        adr = tree.jnt_qposadr[j]
        if jtype == HINGE:
            lo, hi = tree.jnt_range[j]
            freq = rng.uniform(0.05, 0.5, 3)
            phase = rng.uniform(0, 2 * np.pi, 3)
            wave = np.mean([np.sin(2 * np.pi * f * t + p) for f, p in zip(freq, phase)], axis=0)
            centre = rng.uniform(lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo))
            half = min(centre - lo, hi - centre)
            q[:, adr] = centre + 0.9 * half * wave
        elif jtype == FREE:
            q[:, adr] = 0.5 * np.sin(2 * np.pi * 0.1 * t)
            q[:, adr + 1] = 0.3 * np.sin(2 * np.pi * 0.07 * t + 1.0)
            q[:, adr + 2] = tree.qpos0[adr + 2] - 0.05 + 0.03 * np.sin(2 * np.pi * 0.3 * t)
            yaw = 0.8 * np.sin(2 * np.pi * 0.05 * t)
            tilt = 0.1 * np.sin(2 * np.pi * 0.2 * t)
            q[:, adr + 3 : adr + 7] = Rotation.from_euler("ZYX", np.stack([yaw, tilt, 0.5 * tilt], axis=1)).as_quat(
                scalar_first=True
            )
    # Start at the neutral pose and blend into the motion over the first 1.5 s (smoothstep), so
    # that both solvers track from rest instead of jumping to an arbitrary first pose.
    ramp = np.clip(t / 1.5, 0.0, 1.0)
    ramp = (ramp * ramp * (3.0 - 2.0 * ramp))[:, None]
    hinge = np.zeros(tree.nq, dtype=bool)
    hinge[tree.jnt_qposadr[tree.jnt_type == HINGE]] = True
    q[:, hinge] = neutral_pose(tree)[hinge] + ramp * (q[:, hinge] - neutral_pose(tree)[hinge])
    return q


def neutral_pose(tree) -> np.ndarray:
    """Rest pose pulled 5% of the range inside every hinge limit (straight knees are singular for
    differential IK; both solvers start from this same pose)."""
    from retarget.mjcf import HINGE

    q = tree.qpos0.copy()
    for j, jtype in enumerate(tree.jnt_type):
        if jtype == HINGE and tree.jnt_limited[j]:
            lo, hi = tree.jnt_range[j]
            q[tree.jnt_qposadr[j]] = np.clip(q[tree.jnt_qposadr[j]], lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
    return q


def stats(name: str, fps: float, err_m: np.ndarray) -> dict:
    mm = err_m * 1e3
    return {
        "method": name,
        "fps": fps,
        "median": float(np.median(mm)),
        "p95": float(np.percentile(mm, 95)),
        "max": float(mm.max()),
        "under": float(np.mean(np.all(err_m <= TOL_M * (1 + 1e-9), axis=1))),
    }


def run_mink(model_path: Path, q_true: np.ndarray, targets: np.ndarray, max_iters: int, q_start: np.ndarray):
    import mink
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(model_path))
    conf = mink.Configuration(model)
    tasks = [mink.FrameTask(s, "site", position_cost=1.0, orientation_cost=0.0) for s in EFFECTOR_SITES]
    pelvis = mink.FrameTask("pelvis", "body", position_cost=100.0, orientation_cost=100.0)
    site_ids = [model.site(s).id for s in EFFECTOR_SITES]
    limits = [mink.ConfigurationLimit(model)]
    q = q_start.copy()
    nf = len(q_true)
    err = np.zeros((nf, len(EFFECTOR_SITES)))
    iters = np.zeros(nf, dtype=int)
    start = time.perf_counter()
    for f in range(nf):
        q[:7] = q_true[f, :7]
        conf.update(q)
        pelvis_pose = conf.get_transform_frame_to_world("pelvis", "body")
        pelvis.set_target(pelvis_pose)
        for task, tgt in zip(tasks, targets[f]):
            task.set_target(mink.SE3.from_translation(tgt))
        for it in range(max_iters):
            e = np.linalg.norm(conf.data.site_xpos[site_ids] - targets[f], axis=1)
            if np.all(e <= TOL_M):
                break
            v = mink.solve_ik(conf, tasks + [pelvis], 1.0, solver="daqp", damping=1e-3, limits=limits)
            conf.integrate_inplace(v, 1.0)
            iters[f] = it + 1
        err[f] = np.linalg.norm(conf.data.site_xpos[site_ids] - targets[f], axis=1)
        q = conf.q.copy()
    elapsed = time.perf_counter() - start
    return nf / elapsed, err, iters


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--mink-frames", type=int, default=300, help="mink is slow: frames it solves")
    parser.add_argument("--mink-iters", type=int, default=20)
    parser.add_argument("--fps", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model", type=Path, default=REPO / "skeletons" / "humanoid.xml")
    args = parser.parse_args(argv)
    core = pin_one_core()

    t0 = time.perf_counter()
    import mujoco

    from retarget.ik import Effector, SolverOptions, solve
    from retarget.mjcf import compile_mjcf

    import_s = time.perf_counter() - t0

    tree = compile_mjcf(args.model)
    model = mujoco.MjModel.from_xml_path(str(args.model))
    effectors = [
        Effector(s, tree.body_names[model.site_bodyid[model.site(s).id]], model.site_pos[model.site(s).id])
        for s in EFFECTOR_SITES
    ]
    q_true = trajectory(tree, args.frames, args.fps, args.seed)
    data = mujoco.MjData(model)
    targets = np.zeros((args.frames, len(EFFECTOR_SITES), 3))
    site_ids = [model.site(s).id for s in EFFECTOR_SITES]
    for f in range(args.frames):
        data.qpos[:] = q_true[f]
        mujoco.mj_kinematics(model, data)
        targets[f] = data.site_xpos[site_ids]
    q_start = neutral_pose(tree)
    q_init = np.tile(q_start, (args.frames, 1))
    q_init[:, :7] = q_true[:, :7]
    options = SolverOptions()

    t0 = time.perf_counter()
    solve(tree, effectors, targets[:2], qpos_init=q_init[:2], options=options)
    first_call_s = time.perf_counter() - t0

    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        result = solve(tree, effectors, targets, qpos_init=q_init, options=options)
        runs.append(time.perf_counter() - t0)
    ccd_fps = args.frames / min(runs)
    # Check the CCD answer independently with MuJoCo and the limits.
    for f in range(args.frames):
        data.qpos[:] = result.qpos[f]
        mujoco.mj_kinematics(model, data)
        result.error_m[f] = np.linalg.norm(data.site_xpos[site_ids] - targets[f], axis=1)
    lo, hi = tree.jnt_range[1:, 0], tree.jnt_range[1:, 1]
    hinge_q = result.qpos[:, tree.jnt_qposadr[1:]]
    outside = int(np.sum((hinge_q < lo - 1e-9) | (hinge_q > hi + 1e-9)))

    nm = min(args.mink_frames, args.frames)
    rows = [stats(f"CCD (numba, {args.frames} frames)", ccd_fps, result.error_m)]
    if nm > 0:  # --mink-frames 0: the CCD figures only (mink is in the `bench` extra)
        mink_fps, mink_err, mink_iters = run_mink(args.model, q_true[:nm], targets[:nm], args.mink_iters, q_start)
        rows += [
            stats(f"CCD same {nm} frames as mink", ccd_fps, result.error_m[:nm]),
            stats(f"mink daqp ({nm} frames, <= {args.mink_iters} it)", mink_fps, mink_err),
        ]
    else:
        mink_fps, mink_iters = float("nan"), np.zeros(1)
    print(
        f"humanoid {args.model.name}: nq={tree.nq}, {len(EFFECTOR_SITES)} effectors, {args.frames} frames "
        f"at {args.fps:g} fps, core {core}, NUMBA_NUM_THREADS=1"
    )
    print(
        f"import {import_s:.2f} s; first CCD call (compile or cache load) {first_call_s:.2f} s; "
        f"CCD runs {', '.join(f'{r * 1e3:.1f}' for r in runs)} ms"
    )
    print(
        f"CCD iterations/frame mean {result.iterations.mean():.2f} (max {result.iterations.max()}), "
        f"success {result.success.mean():.3f}, joints outside range: {outside}; "
        f"mink iterations/frame mean {mink_iters.mean():.2f}"
    )
    header = f"{'method':<40} {'frames/s':>10} {'median mm':>10} {'p95 mm':>9} {'max mm':>9} {'<1mm':>7}"
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r['method']:<40} {r['fps']:>10.0f} {r['median']:>10.3f} {r['p95']:>9.3f} {r['max']:>9.2f} "
            f"{r['under']:>7.3f}"
        )
    if nm > 0:
        print(f"CCD / mink frames/s: {ccd_fps / mink_fps:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
