"""The stepping check's whole-body tracker on real clips: share tracked, help needed, speed.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_tracker.py [--result /tmp/x.npz] [--clips DIR]
        [--models humanoid,g1]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_tracker.py --log CLIP.bvh [--log-s 1.5]

--result: the bundled sample retargeted onto the bundled humanoid (`retarget run -o /tmp/x.npz`;
made here when the file is missing). --clips: the walking clips of ../shared/mocap/bvh/ (those
that map today are retargeted with default options; the others are listed as skipped).
--models: the bundled humanoid and models of the `robots` extra, found as the tests find them
(tests/robot_models.py; a model not installed is listed as skipped); each clip is retargeted
onto each model and validated on it. For each clip: the rollout without assistance (share of the clip tracked,
fall frame and the check that saw it, mean joint and root errors) and, when it tracks less than
95 %, the rollout with root assistance (the help it needed, median and peak as fractions of body
weight, and the frames). Beside them, what the reference itself asks (from the result, not the
rollout): the dynamic check's root residual (median / p95, m g) and share of frames over a torque
limit, and how often a foot the result does not mark planted still touches the floor (its lowest
point within 5 mm of it) and how fast that point then slides (median, m/s): the floor's
friction holds a touching foot, so a swing foot dragged along the floor catches in the
simulation whatever the tracker does. Two more figures of the reference tell whether it can be
tracked at all: the 95th percentile of its centre of mass's horizontal acceleration (the same
0.15 s Savitzky-Golay derivative the tracker follows) against the most the floor's friction can
give, mu g = 7.8 m/s^2, with the pelvis's vertical acceleration in the source clip and in the
result (jitter the retargeting adds); and the median root residual torque over the frames with
one foot on the floor (a body following its joints on one foot tips at about that share of
g / h: 0.1 m g h tips it by 0.5 * 0.1 g / h * t^2 = 0.08 rad in a 0.4 s stance); and how far
outside the hull of its support points the zero-moment point of its centre of mass lies, with
the tracker's 0.15 s derivatives and with 0.5 s ones (see zmp_outside_support). Then the
per-step cost (MuJoCo step, QP build, QP solve) on the bundled humanoid against a bare
`mj_step` loop of the same model, and the speed against real time. Run on one core: the env variable keeps OpenBLAS to one
thread (set here before numpy loads when it is not set).

--log CLIP (a file name of --clips, or "sample") prints, for the first --log-s seconds, every
25th control step: QP status, the floor contacts (stance or leaving, per body), root height and
tilt error, the worst joint errors and the saturated actuators.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial import ConvexHull, QhullError  # noqa: E402

from retarget.errors import RetargetError  # noqa: E402
from retarget.mjcf import prepare_target  # noqa: E402
from retarget.pipeline import RunOptions, retarget_clip  # noqa: E402
from retarget.resources import sample_path  # noqa: E402
from retarget.result import load_npz, save_npz  # noqa: E402
from retarget.validation import ValidationConfig, validate_result  # noqa: E402
from retarget.validation.dynamic import smooth_derivatives  # noqa: E402
from retarget.validation.inputs import resolve_target, target_roles  # noqa: E402
from retarget.validation.kinematic import kinematic_pass  # noqa: E402
from retarget.validation.prepared import prepare  # noqa: E402
from retarget.validation.rollout import _interp  # noqa: E402
from retarget.validation.targets import ReferenceTasks, centre_of_mass  # noqa: E402
from retarget.validation.tracker import WholeBodyTracker  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from pelvis_quality import source_pelvis  # noqa: E402  (bench/, the script's own folder)
from robot_models import robot_path  # noqa: E402

WALKS = (
    "bandai_walk_6ch.bvh",
    "lafan_names_metres_momask_template.bvh",
    "smpl_smpl2bvh_names_momask.bvh",
    "root_above_pelvis_walkcircle_sst.bvh",
    "xsens_100style_deg0to360_camdm.bvh",
)


def _worst(rows) -> str:
    """The runs of frames with the most help, with their peak force [m g]."""
    return ", ".join(f"{a}-{b} ({force:.1f})" if b > a else f"{a} ({force:.1f})" for a, b, force, _ in rows[:3])


SKIM_M = 0.005  # a swing foot's lowest point this close to the floor touches it
GRAVITY = 9.81
ZMP_WINDOWS_S = (0.15, 0.5)  # the tracker's smoothing, and a smoothing that removes jitter
FRICTION = 0.8  # [dynamic] friction of validation.toml


def _model(result=None):
    """The model a result was made for (the bundled humanoid without one), as validation loads it."""
    if result is None:
        model = mujoco.MjModel.from_xml_path(str(REPO / "skeletons" / "humanoid.xml"))
        return model, prepare(model)
    path = resolve_target(result)
    model, _ = prepare_target(path, None, floor=True)
    return model, prepare(model, None, target_roles(model, path))


def _source_pelvis(result) -> int:
    """The source joint that is the lowest common ancestor of the two feet's joints."""
    return source_pelvis(list(result.source_names), result.source_parents, result.info.get("source_foot_joints") or {})


def reference_feasibility(result, report) -> dict:
    """CoM horizontal acceleration p95 [m/s^2]; pelvis vertical acceleration p95 in the source
    and in the result [m/s^2]; median residual torque over one-foot frames [m g h]."""
    model, prep = _model(result)
    kp = kinematic_pass(prep, result.qpos)
    com = centre_of_mass(model, kp.xpos, kp.xmat)
    _, acc = smooth_derivatives(np.diff(com, axis=0), result.fps, 0.15, 3)
    dt2 = result.fps**2
    out = {
        "com_acc_p95": float(np.percentile(np.linalg.norm(acc[:, :2], axis=1), 95)),
        "pelvis_acc_result_p95": float(np.percentile(np.abs(np.diff(result.qpos[:, 2], 2)) * dt2, 95)),
    }
    if result.source_pos is not None:
        z = result.source_pos[:, _source_pelvis(result), 2]
        out["pelvis_acc_source_p95"] = float(np.percentile(np.abs(np.diff(z, 2)) * dt2, 95))
    touching = np.stack([kp.points[:, prep.point_side == side, 2].min(axis=1) < SKIM_M for side in (0, 1)], axis=1)
    one = touching.sum(axis=1) == 1
    torque = report.dynamic.residual_torque
    out["single_stance_torque_median"] = float(np.median(torque[one])) if one.any() else 0.0
    for window in ZMP_WINDOWS_S:
        out[f"zmp_outside_{window}"] = zmp_outside_support(prep, kp, com, result.fps, window)
    return out


def nearest_in_hull(point: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(2,) the point of the convex hull of `points` (K, 2) nearest to `point` (itself inside)."""
    if len(points) >= 3:
        try:
            hull = ConvexHull(points)
        except QhullError:  # collinear: the segment's ends are among the points
            hull = None
        if hull is not None:
            if np.all(hull.equations[:, :2] @ point + hull.equations[:, 2] <= 1e-12):
                return point
            ring = points[hull.vertices]
        else:
            ring = points
    else:
        ring = points
    a, b = ring, np.roll(ring, -1, axis=0)
    edge = b - a
    t = np.clip(np.einsum("kd,kd->k", point - a, edge) / np.maximum(np.einsum("kd,kd->k", edge, edge), 1e-18), 0, 1)
    near = a + t[:, None] * edge
    return near[np.argmin(np.linalg.norm(near - point, axis=1))]


def zmp_outside_support(prep, kp, com: np.ndarray, fps: float, window_s: float) -> tuple[float, float]:
    """Where the reference's floor force would have to act: the zero-moment point of the centre
    of mass, p = c_xy - a_xy c_z / (g + a_z) (a point mass; a: the Savitzky-Golay acceleration,
    window window_s, cubic), against the convex hull of the support points within SKIM_M of the
    floor. Returns the median distance outside the hull [m] over the frames with support, and
    the share of them more than 2 cm outside: no controller tracks a frame whose point is
    outside its support without tipping (the floor only pushes inside it)."""
    _, a = smooth_derivatives(np.diff(com, axis=0), fps, window_s, 3)
    zmp = com[:, :2] - a[:, :2] * com[:, 2:3] / (GRAVITY + a[:, 2:3])
    feet = prep.point_side >= 0
    outside = []
    for i in range(len(com)):
        pts = kp.points[i, feet]
        down = pts[pts[:, 2] < SKIM_M, :2]
        if len(down):
            outside.append(float(np.linalg.norm(zmp[i] - nearest_in_hull(zmp[i], down))))
    d = np.array(outside)
    return (float(np.median(d)), float(np.mean(d > 0.02))) if d.size else (0.0, 0.0)


def swing_drag(result) -> tuple[float, float]:
    """Share of non-planted foot-frames whose lowest point is within SKIM_M of the floor, and the
    median horizontal speed [m/s] of that (material) point to the next frame."""
    model, prep = _model(result)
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
    row = {
        "clip": name,
        "frames": result.num_frames,
        "duration_s": (result.num_frames - 1) / result.fps,
        "free": report.rollout.summary,
        "verdict": report.verdict,
        "failed": report.failed,
        "dynamic": report.dynamic.summary,
        "drag": swing_drag(result),
        "feasibility": reference_feasibility(result, report),
    }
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


def log_steps(result, seconds: float, every: int = 25) -> None:
    """Per-step diagnosis of the unassisted rollout (see the module doc)."""
    from retarget.validation import RolloutSettings

    model, prep = _model(result)
    kp = kinematic_pass(prep, result.qpos)
    qvel, qacc = smooth_derivatives(kp.dq, result.fps, 0.15, 3)
    low = np.stack([kp.points[:, prep.point_side == side, 2].min(axis=1) for side in (0, 1)], axis=1)
    com = centre_of_mass(model, kp.xpos, kp.xmat)
    tasks = ReferenceTasks.build(kp.xpos, kp.xmat, low, prep.feet, result.fps, 0.15, 3, com)
    tracker = WholeBodyTracker(prep, RolloutSettings(), FRICTION, 4)
    sim = tracker.model
    data = mujoco.MjData(sim)
    data.qpos[:], data.qvel[:] = result.qpos[0], qvel[0]
    q_ref, err, up = np.empty(sim.nq), np.empty(sim.nv), np.empty(9)
    root = prep.root_body
    for n in range(int(seconds / sim.opt.timestep)):
        mujoco.mj_step1(sim, data)
        i, w = _interp(result.qpos, kp.dq, sim, n * sim.opt.timestep * result.fps, q_ref)
        j = min(i + 1, result.num_frames - 1)
        step = tracker.control(
            data, q_ref, qvel[i] * (1 - w) + qvel[j] * w, qacc[i] * (1 - w) + qacc[j] * w, None, tasks.at(i, w)
        )
        if n % every == 0:
            mujoco.mj_differentiatePos(sim, err, 1.0, data.qpos, q_ref)
            mujoco.mju_quat2Mat(up, data.xquat[root])
            tilt_sim = np.degrees(np.arccos(np.clip(up[8], -1, 1)))
            mujoco.mju_quat2Mat(up, q_ref[3:7])
            tilt_ref = np.degrees(np.arccos(np.clip(up[8], -1, 1)))
            bodies = prep.body_names
            touching = sorted(
                {bodies[b] for b in tracker.model.geom_bodyid[data.contact.geom[: data.ncon]].ravel() if b}
            )
            joints = np.argsort(-np.abs(err[6:]))[:3] + 6
            sat = [
                prep.dof_names[k]
                for k in tracker.act
                if step.tau[k] >= prep.torque_hi[k] - 1e-6 or step.tau[k] <= prep.torque_lo[k] + 1e-6
            ]
            print(
                f"t {n * sim.opt.timestep:5.2f} s frame {i:4d} qp {'ok' if step.solved else 'FAILED'} "
                f"touching {touching} contacts in the QP {len(step.contact_pos)} "
                f"root dz {data.xpos[root, 2] - q_ref[2]:+.3f} m tilt {tilt_sim:4.1f}/{tilt_ref:4.1f} deg "
                f"worst {[(prep.dof_names[k], round(float(err[k]), 2)) for k in joints]} saturated {sat}"
            )
        mujoco.mj_step2(sim, data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--result", type=Path, default=Path("/tmp/x.npz"))
    parser.add_argument("--clips", type=Path, default=REPO.parent / "shared" / "mocap" / "bvh")
    parser.add_argument("--no-walks", action="store_true", help="only the bundled sample")
    parser.add_argument(
        "--models",
        default="humanoid,g1",
        help="humanoid (bundled) and models of the robots extra (tests/robot_models.py)",
    )
    parser.add_argument("--dynamic-balance", action="store_true", help="retarget with options.dynamic_balance")
    parser.add_argument("--smooth-pelvis", action="store_true", help="retarget with options.smooth_pelvis")
    parser.add_argument("--walks", default=",".join(WALKS), help="the walk files of --clips to run (comma-separated)")
    parser.add_argument("--log", help="per-step diagnosis of this clip (a file of --clips, or 'sample')")
    parser.add_argument("--log-s", type=float, default=1.5, help="seconds to log")
    args = parser.parse_args()
    if args.log:
        clip = sample_path() if args.log == "sample" else args.clips / args.log
        log_steps(retarget_clip(clip, RunOptions()).result, args.log_s)
        return

    rows = []
    skipped = []
    for model_name in args.models.split(","):
        target = None if model_name == "humanoid" else robot_path(model_name)
        if model_name != "humanoid" and target is None:
            skipped.append((model_name, "not installed (pip install -e '.[robots]')"))
            continue
        options = RunOptions(
            target=None if target is None else str(target),
            dynamic_balance=args.dynamic_balance,
            smooth_pelvis=args.smooth_pelvis,
        )
        if target is None and options == RunOptions():
            if not args.result.is_file():
                print(f"making {args.result} (retarget run of the bundled sample)...")
                save_npz(args.result, retarget_clip(sample_path(), options).result)
            sample = load_npz(args.result)
        else:
            sample = retarget_clip(sample_path(), options).result
        rows.append(track(f"{model_name}: bundled sample (CMU 01_01)", sample))
        if args.no_walks or not args.clips.is_dir():
            continue
        for name in args.walks.split(","):
            path = args.clips / name
            if not path.is_file():
                skipped.append((name, "not present"))
                continue
            try:
                result = retarget_clip(path, options).result
            except RetargetError as exc:
                skipped.append((f"{model_name}: {name}", str(exc).splitlines()[0][:90]))
                continue
            rows.append(track(f"{model_name}: {name}", result))

    print(
        "\n| clip | frames | s | tracked, no help | fall (frame, check) | joint err rad | root err m "
        "| peak torque ratio | with help: tracked | help median / peak m g | most help at frames (peak m g) "
        "| us/step (MuJoCo + QP build + solve) | x real time |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = r["free"]
        fall = f"{f['fall_frame']}, {f['fall_check']}" if f["fell"] else "none"
        a = r.get("assisted")
        helped = (
            (
                f"{a['tracked_fraction']:.1%} | {a['assist_force_median']:.3f} / {a['assist_force_peak']:.2f} | "
                f"{_worst(a['assist_worst'])}"
            )
            if a
            else "- | - | -"
        )
        cost = (
            f"{f['us_per_step']:.0f} ({f['us_per_step_mujoco']:.0f} + {f['us_per_step_qp_build']:.0f} + "
            f"{f['us_per_step_qp_solve']:.0f})"
        )
        print(
            f"| {r['clip']} | {r['frames']} | {r['duration_s']:.1f} | {f['tracked_fraction']:.1%} | {fall} "
            f"| {f['joint_error_mean_rad']:.3f} | {f['root_error_mean_m']:.3f} | {f['peak_torque_ratio']:.2f} "
            f"| {helped} | {cost} | {f['real_time_factor']:.2f} |"
        )
    print("\nwhat the reference asks (dynamic check; swing feet on the floor):")
    print(
        "| clip | root residual median / p95 m g | frames over a torque limit | worst joint (x limit) "
        f"| swing foot-frames within {SKIM_M * 1e3:g} mm of the floor | their sliding speed median m/s |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        d = r["dynamic"]
        share, speed = r["drag"]
        print(
            f"| {r['clip']} | {d['residual_force_median']:.3f} / {d['residual_force_p95']:.2f} "
            f"| {d['torque_over_fraction']:.1%} | {d['worst_joint']} ({d['worst_joint_ratio']:.1f}) "
            f"| {share:.0%} | {speed:.2f} |"
        )
    print(
        f"\ncan it be tracked (centre of mass acceleration against mu g = {FRICTION * 9.81:.1f} m/s^2; pelvis "
        "jitter; imbalance on one foot):"
    )
    print(
        "| clip | CoM horizontal acc p95 m/s^2 | pelvis vertical acc p95 source -> result m/s^2 "
        "| one-foot frames: median root residual torque m g h "
        "| ZMP outside the support, median m / share > 2 cm (CoM smoothed 0.15 s; 0.5 s) |"
    )
    print("|---|---|---|---|---|")
    for r in rows:
        q = r["feasibility"]
        src = f"{q['pelvis_acc_source_p95']:.1f}" if "pelvis_acc_source_p95" in q else "-"
        print(
            f"| {r['clip']} | {q['com_acc_p95']:.1f} | {src} -> {q['pelvis_acc_result_p95']:.1f} "
            f"| {q['single_stance_torque_median']:.3f} "
            f"| {' ; '.join(f'{m:.3f} / {share:.0%}' for m, share in (q[f'zmp_outside_{w}'] for w in ZMP_WINDOWS_S))} |"
        )
    for name, why in skipped:
        print(f"skipped {name}: {why}")

    # per-step cost on the run that simulated the most steps (the assisted one runs to the end)
    runs = [r.get("assisted") or r["free"] for r in rows if r["clip"].startswith("humanoid:")]
    if not runs:
        return
    longest = max(runs, key=lambda s: s["steps"])
    bare = bare_step_us(str(REPO / "skeletons" / "humanoid.xml"))
    print(f"\nper physics step ({longest['steps']} steps of {longest['timestep_s'] * 1e3:g} ms, bundled humanoid):")
    for label, key in (
        ("MuJoCo mj_step1 + mj_step2", "us_per_step_mujoco"),
        ("QP build", "us_per_step_qp_build"),
        ("QP solve (daqp)", "us_per_step_qp_solve"),
        ("whole control loop", "us_per_step"),
    ):
        print(f"  {label:28} {longest[key]:7.1f} us")
    print(f"  {'bare mj_step loop':28} {bare:7.1f} us")
    print(
        f"  real time: {longest['timestep_s'] * 1e6:.0f} us of simulated time per step -> "
        f"{longest['real_time_factor']:.2f}x real time"
    )


if __name__ == "__main__":
    main()
