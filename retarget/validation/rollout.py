"""Stepping check: can the model, under physics and its own torque limits, follow the motion?

The rollout starts from the first frame (its smoothed velocity included) on the model (free
root, contacts, gravity) and runs the closed-loop whole-body tracker of `tracker.py` at every
physics step (or every `control_every` steps, the torques held in between): `mj_step1`, one QP
for joint torques and contact forces, `mj_step2`. The reference
between clip frames is interpolated in the tangent space (q_i integrated by a share of the
displacement to q_{i+1}); its velocities and accelerations are the Savitzky-Golay derivatives of
the dynamic check, interpolated linearly.

At every clip frame the simulated pose is compared with the reference. The tracker has fallen
when the root or head height leaves the reference by more than `max_height_deviation_m`, the
root drifts more than `max_horizontal_deviation_m` horizontally, or the state is no longer
finite; the rollout stops there and reports the frame and the check that saw it. With root
assistance the QP may add a residual wrench on the root (penalised): the help the motion needs,
as fractions of body weight m g (force) and m g h (torque, h the rest-pose height of the centre
of mass above the soles).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from .. import progress
from .config import RolloutSettings
from .kinematic import PROGRESS_EVERY, KinematicPass
from .prepared import PreparedModel
from .targets import ReferenceTasks, centre_of_mass
from .tracker import WholeBodyTracker


@dataclass(frozen=True, eq=False)
class RolloutReport:
    """Stepping figures; per-frame arrays cover the frames simulated (S <= F).

    qpos: (S, nq) simulated generalised positions at the clip frames.
    joint_error_rad: (S,) mean |angle error| over the joints (root excluded) [rad].
    root_error_m: (S,) distance of the simulated root from the reference root [m].
    root_height_m / root_height_ref_m: (S,) simulated and reference root height [m].
    root_height_error_m, head_height_error_m: (S,) signed height errors sim - ref [m].
    effector_error_m: (S,) distance of the worst end body (leaves of the tree: hands, feet,
        head) from its reference position [m].
    contact_force_n: (S,) total normal force of the floor in the simulation [N];
    planned_force_n: (S,) the same planned by the QP [N].
    contacts: (S, 2) bool, a geom of the left / right foot touches the floor in the simulation.
    assist_force / assist_torque: (S,) root assistance |F| / (m g), |T| / (m g h) (zero when off).
    torque_ratio: (S,) largest |joint torque| / actuator limit (<= 1 by construction).
    on_track: (S,) bool, the frame is before any fall and within max_frame_root_error_m and
        max_frame_effector_error_m of the reference; tracked_frames: how many of the F are.
    fall_check: None, or which check saw the fall ("root_height", "head_height",
        "root_horizontal", "diverged").
    """

    qpos: np.ndarray
    joint_error_rad: np.ndarray
    root_error_m: np.ndarray
    root_height_m: np.ndarray
    root_height_ref_m: np.ndarray
    root_height_error_m: np.ndarray
    head_height_error_m: np.ndarray
    effector_error_m: np.ndarray
    contact_force_n: np.ndarray
    planned_force_n: np.ndarray
    contacts: np.ndarray
    assist_force: np.ndarray
    assist_torque: np.ndarray
    torque_ratio: np.ndarray
    on_track: np.ndarray
    tracked_frames: int
    fell: bool
    fall_check: str | None
    summary: dict
    plot_joints: tuple[str, ...] = ()
    plot_joint_ref: np.ndarray | None = None  # (S, k) reference angles of plot_joints [rad]
    plot_joint_sim: np.ndarray | None = None  # (S, k) simulated angles [rad]


def end_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Bodies without children (hands, feet, head): the effectors of the tracking error."""
    has_child = np.zeros(model.nbody, bool)
    has_child[model.body_parentid[1:]] = True
    return np.flatnonzero(~has_child[1:]) + 1


def _plot_joints(prep: PreparedModel, qpos: np.ndarray) -> np.ndarray:
    """Joint ids of a few hinges worth showing: the four that move most in the reference
    (largest standard deviation of the angle)."""
    model = prep.model
    hinges = [j for j in range(model.njnt) if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]
    hinges.sort(key=lambda j: -float(qpos[:, model.jnt_qposadr[j]].std()))
    return np.array(hinges[:4], int)


def _interp(qpos: np.ndarray, dq: np.ndarray, model: mujoco.MjModel, s: float, out: np.ndarray) -> tuple[int, float]:
    f = qpos.shape[0]
    i = min(int(np.floor(s)), f - 1)
    w = s - i
    out[:] = qpos[i]
    if i < f - 1 and w > 0:
        mujoco.mj_integratePos(model, out, dq[i], w)
    return i, w


def run_rollout(
    prep: PreparedModel,
    kp: KinematicPass,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    fps: float,
    settings: RolloutSettings,
    friction: float = 0.8,
    cone_edges: int = 4,
    smoothing_window_s: float = 0.15,
    smoothing_polyorder: int = 3,
) -> RolloutReport:
    """Track `qpos` (F, nq) at `fps`, velocities / accelerations (F, nv); the feet's targets
    are differentiated with the same smoothing as those (window [s], polynomial order)."""
    tracker = WholeBodyTracker(prep, settings, friction, cone_edges)
    model = tracker.model
    foot_low = np.stack([kp.points[:, prep.point_side == side, 2].min(axis=1) for side in (0, 1)], axis=1)
    com = centre_of_mass(model, kp.xpos, kp.xmat)
    tasks = ReferenceTasks.build(
        kp.xpos, kp.xmat, foot_low, prep.feet, fps, smoothing_window_s, smoothing_polyorder, com
    )
    data = mujoco.MjData(model)
    f = qpos.shape[0]
    dt = model.opt.timestep
    duration = (f - 1) / fps
    nstep = int(np.ceil(duration / dt - 1e-9))
    weight = prep.mass_kg * prep.gravity_m_s2
    ends = end_bodies(model)
    feet_side = tracker.body_side

    data.qpos[:] = qpos[0]
    data.qvel[:] = qvel[0]
    q_ref = np.empty(model.nq)
    sim_q = np.empty((f, model.nq))
    rec = {
        k: np.zeros(f)
        for k in (
            "root_err",
            "root_z",
            "root_dz",
            "head_dz",
            "eff",
            "force",
            "planned",
            "assist_f",
            "assist_t",
            "ratio",
        )
    }
    sim_contacts = np.zeros((f, 2), bool)
    timer = {"build": 0.0, "solve": 0.0}
    step_s = 0.0
    frame = 0
    fall_frame, fall_check = None, None
    step_out = None
    assist_f_peak = assist_t_peak = 0.0
    ratio_peak = 0.0
    saturated_steps = 0
    force6 = np.zeros(6)
    root_b, head_b = prep.root_body, prep.head_body
    wall_start = time.perf_counter()
    n = 0
    progress.report("validating: physics rollout", 0, f)
    while True:
        t0 = time.perf_counter()
        mujoco.mj_step1(model, data)
        step_s += time.perf_counter() - t0
        record = []
        while frame < f and frame / fps <= n * dt + 0.5 * dt:
            record.append(frame)
            frame += 1
            if frame % PROGRESS_EVERY == 0:
                progress.report("validating: physics rollout", frame, f)
        for k in record:
            sim_q[k] = data.qpos
            if not np.all(np.isfinite(data.qpos)):
                fall_frame, fall_check = k, "diverged"
                break
            ref = kp.xpos[k]
            rec["root_err"][k] = np.linalg.norm(data.xpos[root_b] - ref[root_b])
            rec["root_z"][k] = data.xpos[root_b, 2]
            rec["root_dz"][k] = data.xpos[root_b, 2] - ref[root_b, 2]
            rec["head_dz"][k] = data.xpos[head_b, 2] - ref[head_b, 2]
            rec["eff"][k] = np.linalg.norm(data.xpos[ends] - ref[ends], axis=1).max()
            if prep.has_free_root:
                if abs(rec["root_dz"][k]) > settings.max_height_deviation_m:
                    fall_frame, fall_check = k, "root_height"
                elif abs(rec["head_dz"][k]) > settings.max_height_deviation_m:
                    fall_frame, fall_check = k, "head_height"
                elif np.linalg.norm(data.xpos[root_b, :2] - ref[root_b, :2]) > settings.max_horizontal_deviation_m:
                    fall_frame, fall_check = k, "root_horizontal"
            if fall_frame is not None:
                break
        if fall_frame is not None or n >= nstep:
            if fall_frame is None and record:  # the last frame: its contact forces, same controls
                mujoco.mj_forward(model, data)
                _contact_figures(model, data, record, feet_side, force6, rec, sim_contacts)
                for k in record:
                    rec["planned"][k], rec["assist_f"][k] = rec["planned"][k - 1], rec["assist_f"][k - 1]
                    rec["assist_t"][k], rec["ratio"][k] = rec["assist_t"][k - 1], rec["ratio"][k - 1]
            break
        if n % settings.control_every == 0:  # otherwise qfrc_applied holds the last control
            s = n * dt * fps
            i, w = _interp(qpos, kp.dq, model, s, q_ref)
            j = min(i + 1, f - 1)
            v_ref = qvel[i] * (1 - w) + qvel[j] * w
            a_ref = qacc[i] * (1 - w) + qacc[j] * w
            step_out = tracker.control(data, q_ref, v_ref, a_ref, timer, tasks.at(i, w))
            ratio = tracker.torque_ratio(step_out.tau)
            ratio_peak = max(ratio_peak, ratio)
            af = float(np.linalg.norm(step_out.root_wrench[:3]) / weight)
            at = float(np.linalg.norm(step_out.root_wrench[3:]) / (weight * prep.com_height_m))
            assist_f_peak, assist_t_peak = max(assist_f_peak, af), max(assist_t_peak, at)
        saturated_steps += ratio >= 1.0 - 1e-6
        t0 = time.perf_counter()
        mujoco.mj_step2(model, data)
        step_s += time.perf_counter() - t0
        _contact_figures(model, data, record, feet_side, force6, rec, sim_contacts)
        for k in record:
            rec["planned"][k] = (
                float(step_out.contact_force[:, 2].sum())
                if step_out is not None and step_out.contact_force.size
                else 0.0
            )
            rec["assist_f"][k], rec["assist_t"][k], rec["ratio"][k] = af, at, ratio
        n += 1
    wall = time.perf_counter() - wall_start
    progress.report("validating: physics rollout", f, f)  # a fall ends the rollout early

    simulated = frame if fall_frame is None else fall_frame + 1
    sim_q = sim_q[:simulated]
    return _report(
        prep,
        kp,
        qpos,
        sim_q,
        rec,
        sim_contacts[:simulated],
        fall_frame,
        fall_check,
        f,
        fps,
        n,
        wall,
        step_s,
        timer,
        tracker,
        settings,
        dict(
            assist_force_peak_all=assist_f_peak,
            assist_torque_peak_all=assist_t_peak,
            ratio_peak=ratio_peak,
            saturated_steps=int(saturated_steps),
        ),
    )


def _contact_figures(model, data, frames, feet_side, force6, rec, sim_contacts) -> None:
    """Total floor normal force [N] and which feet touch the floor, at the state of `data`."""
    for k in frames:
        total = 0.0
        for c in range(data.ncon):
            bodies = model.geom_bodyid[data.contact.geom[c]]
            if (bodies[0] == 0) == (bodies[1] == 0):
                continue
            mujoco.mj_contactForce(model, data, c, force6)
            total += force6[0]
            side = feet_side[bodies[1] if bodies[0] == 0 else bodies[0]]
            if side >= 0:
                sim_contacts[k, side] = True
        rec["force"][k] = total


def _runs(mask: np.ndarray) -> list[list[int]]:
    """[first, last] frame of each run of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [[int(a), int(b) - 1] for a, b in zip(edges[::2], edges[1::2])]


def _worst_runs(runs: list[list[int]], force: np.ndarray, torque: np.ndarray, keep: int = 4) -> list[list]:
    """The `keep` runs of frames with the most help: [first, last, peak force [m g], peak
    torque [m g h]], largest peak (force or torque) first."""
    rows = [[a, b, float(force[a : b + 1].max()), float(torque[a : b + 1].max())] for a, b in runs]
    rows.sort(key=lambda r: -max(r[2], r[3]))
    return rows[:keep]


def _report(
    prep,
    kp,
    qpos,
    sim_q,
    rec,
    sim_contacts,
    fall_frame,
    fall_check,
    f,
    fps,
    steps,
    wall,
    step_s,
    timer,
    tracker,
    settings,
    peaks,
) -> RolloutReport:
    s = sim_q.shape[0]
    model = prep.model
    joint_dofs = np.zeros(model.nv, bool)
    for j in range(model.njnt):
        if int(model.jnt_type[j]) in (
            int(mujoco.mjtJoint.mjJNT_HINGE),
            int(mujoco.mjtJoint.mjJNT_SLIDE),
            int(mujoco.mjtJoint.mjJNT_BALL),
        ):
            adr = int(model.jnt_dofadr[j])
            joint_dofs[adr : adr + (3 if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_BALL) else 1)] = True
    err = np.empty((s, model.nv))
    for i in range(s):
        mujoco.mj_differentiatePos(model, err[i], 1.0, qpos[i], sim_q[i])
    joint_err = np.abs(err[:, joint_dofs]).mean(axis=1) if joint_dofs.any() else np.zeros(s)
    cut = {k: v[:s] for k, v in rec.items()}
    before_fall = f if fall_frame is None else fall_frame
    duration = (f - 1) / fps
    window = slice(0, max(before_fall, 1))
    on_track = np.zeros(f, bool)
    on_track[:before_fall] = (
        (cut["root_err"] <= settings.max_frame_root_error_m) & (cut["eff"] <= settings.max_frame_effector_error_m)
    )[:before_fall]
    pick = lambda a, fn: float(fn(a[window])) if s else 0.0  # noqa: E731
    assist_f, assist_t = cut["assist_f"], cut["assist_t"]
    needed = (assist_f > settings.assist_report_fraction) | (assist_t > settings.assist_report_fraction)
    control_steps = max(steps, 1)
    summary = {
        "fell": fall_frame is not None,
        "fall_frame": fall_frame,
        "fall_check": fall_check,
        "fall_s": None if fall_frame is None else fall_frame / fps,
        "tracked_frames": int(on_track.sum()),
        "tracked_fraction": float(on_track.mean()),
        "off_track_frames": _runs(~on_track[:before_fall]),
        "frames": f,
        "duration_s": duration,
        "assist": tracker.assist,
        "joint_error_mean_rad": pick(joint_err, np.mean),
        "joint_error_max_rad": pick(joint_err, np.max),
        "root_error_mean_m": pick(cut["root_err"], np.mean),
        "root_error_max_m": pick(cut["root_err"], np.max),
        "effector_error_mean_m": pick(cut["eff"], np.mean),
        "effector_error_max_m": pick(cut["eff"], np.max),
        "assist_force_median": pick(assist_f, np.median),
        "assist_force_peak": peaks["assist_force_peak_all"],
        "assist_torque_median": pick(assist_t, np.median),
        "assist_torque_peak": peaks["assist_torque_peak_all"],
        "assist_frames": _runs(needed),
        "assist_worst": _worst_runs(_runs(needed), assist_f, assist_t),
        "peak_torque_ratio": peaks["ratio_peak"],
        "saturated_fraction": peaks["saturated_steps"] / control_steps,
        "qp_failures": int(tracker.failures),
        "steps": int(steps),
        "timestep_s": float(model.opt.timestep),
        "wall_s": wall,
        "real_time_factor": (steps * model.opt.timestep) / wall if wall > 0 else 0.0,
        "us_per_step": wall / control_steps * 1e6,
        "us_per_step_mujoco": step_s / control_steps * 1e6,
        "us_per_step_qp_build": timer["build"] / control_steps * 1e6,
        "us_per_step_qp_solve": timer["solve"] / control_steps * 1e6,
    }
    joints = _plot_joints(prep, qpos)
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) or f"joint{j}" for j in joints)
    adr = model.jnt_qposadr[joints]
    return RolloutReport(
        qpos=sim_q,
        joint_error_rad=joint_err,
        root_error_m=cut["root_err"],
        root_height_m=cut["root_z"],
        root_height_ref_m=kp.xpos[:s, prep.root_body, 2].copy(),
        root_height_error_m=cut["root_dz"],
        head_height_error_m=cut["head_dz"],
        effector_error_m=cut["eff"],
        contact_force_n=cut["force"],
        planned_force_n=cut["planned"],
        contacts=sim_contacts,
        assist_force=assist_f,
        assist_torque=assist_t,
        torque_ratio=cut["ratio"],
        on_track=on_track[:s],
        tracked_frames=int(on_track.sum()),
        fell=fall_frame is not None,
        fall_check=fall_check,
        summary=summary,
        plot_joints=names,
        plot_joint_ref=qpos[:s][:, adr].copy(),
        plot_joint_sim=sim_q[:, adr].copy(),
    )
