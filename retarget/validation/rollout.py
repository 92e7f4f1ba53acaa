"""Stepping check: can the model's own actuators track the motion under physics?

The rollout starts from the first frame (its smoothed velocity included) on the model as it is
(free root, contacts, gravity) and drives every joint actuator toward the reference, which is
linearly interpolated between clip frames at each physics step:

- position servos (affine bias) get the reference as their target;
- motors (fixed gain, no bias) become PD servos inside MuJoCo on a copy of the model: stiffness
  = torque limit / `motor_saturation_rad`, damping for `motor_damping_ratio` against the joint's
  rest-pose inertia, force limited to the motor's own range (gear x gain x ctrlrange), and
  the copy integrates with implicitfast instead of Euler (servo damping integrated implicitly);
- with `feedforward`, the joint torques of the inverse dynamics and the reference velocity are
  folded into the targets: target = q_ref + (kv qd_ref + tau_ff) / kp.

Because the feedback runs inside MuJoCo, the whole clip is an open-loop control sequence for
`mujoco.rollout`, simulated in chunks so that it can stop at the first fall. The tracker has
fallen when the root or head height leaves the reference by more than a threshold, or the root
drifts too far horizontally.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from .config import RolloutSettings
from .kinematic import KinematicPass
from .prepared import PreparedModel

_J = mujoco.mjtJoint
DEFAULT_MOTOR_HZ = 10.0  # PD bandwidth for motors without a control range


@dataclass(frozen=True, eq=False)
class RolloutReport:
    """Stepping figures; per-frame arrays cover the frames simulated (S <= F).

    joint_error_rad: (S,) mean |angle error| over the joints (root excluded) [rad].
    root_error_m: (S,) distance of the simulated root from the reference root [m].
    root_height_error_m, head_height_error_m: (S,) signed height errors sim - ref [m].
    tracked_frames: frames before the first fall (F when it never falls).
    """

    joint_error_rad: np.ndarray
    root_error_m: np.ndarray
    root_height_error_m: np.ndarray
    head_height_error_m: np.ndarray
    tracked_frames: int
    fell: bool
    summary: dict


@dataclass(frozen=True, eq=False)
class _Servos:
    model: mujoco.MjModel
    act: np.ndarray  # actuator ids driven toward the reference
    qadr: np.ndarray  # qpos address of each one's joint
    dof: np.ndarray  # dof address
    gear: np.ndarray
    kp: np.ndarray  # actuator-space stiffness
    kv: np.ndarray  # actuator-space damping
    share: np.ndarray  # share of the dof's feedforward torque


def servo_model(prep: PreparedModel, settings: RolloutSettings) -> _Servos:
    """Copy of the model whose joint actuators are all position servos (see module doc)."""
    model = copy.copy(prep.model)
    joint_trn = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
    act, qadr, dof, gear, kp, kv = [], [], [], [], [], []
    converted = False
    for a in range(model.nu):
        j = int(model.actuator_trnid[a, 0])
        if int(model.actuator_trntype[a]) not in joint_trn or int(model.jnt_type[j]) not in (_J.mjJNT_HINGE, _J.mjJNT_SLIDE):
            continue
        g = float(model.actuator_gear[a, 0])
        if g == 0.0:
            continue
        d = int(model.jnt_dofadr[j])
        gaintype, biastype = int(model.actuator_gaintype[a]), int(model.actuator_biastype[a])
        fixed = gaintype == int(mujoco.mjtGain.mjGAIN_FIXED)
        if fixed and biastype == int(mujoco.mjtBias.mjBIAS_AFFINE) and model.actuator_biasprm[a, 1] < 0:
            k_a, v_a = float(model.actuator_gainprm[a, 0]), float(-model.actuator_biasprm[a, 2])
        elif fixed and biastype == int(mujoco.mjtBias.mjBIAS_NONE):
            k_a, v_a = _convert_motor(model, a, g, float(prep.model.dof_M0[d]), settings)
            converted = True
        else:
            continue  # velocity servos, muscles, user-defined gains: left at zero control
        act.append(a), qadr.append(int(model.jnt_qposadr[j])), dof.append(d)
        gear.append(g), kp.append(k_a), kv.append(v_a)
    if converted and int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_EULER):
        # stiff servos made from motors need their damping integrated implicitly (MuJoCo's
        # advice for position actuators with kv); explicit Euler diverges at model time steps
        model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    dof_arr = np.array(dof, np.int64)
    counts = np.bincount(dof_arr, minlength=model.nv) if dof_arr.size else np.zeros(model.nv)
    share = 1.0 / counts[dof_arr] if dof_arr.size else np.zeros(0)
    return _Servos(model, np.array(act, np.int64), np.array(qadr, np.int64), dof_arr,
                   np.array(gear), np.array(kp), np.array(kv), share)


def _convert_motor(model: mujoco.MjModel, a: int, gear: float, inertia: float,
                   settings: RolloutSettings) -> tuple[float, float]:
    gain = float(model.actuator_gainprm[a, 0])
    inertia = max(inertia, 1e-6)
    if model.actuator_ctrllimited[a] and gain != 0.0:
        force = np.sort(gain * np.array(model.actuator_ctrlrange[a], float))
        torque_max = abs(gear) * float(np.max(np.abs(force)))
        kp_joint = torque_max / settings.motor_saturation_rad
        model.actuator_forcelimited[a] = 1
        model.actuator_forcerange[a] = force
    else:
        kp_joint = (2.0 * np.pi * DEFAULT_MOTOR_HZ) ** 2 * inertia
    kd_joint = 2.0 * settings.motor_damping_ratio * np.sqrt(kp_joint * inertia)
    k_a, v_a = kp_joint / gear**2, kd_joint / gear**2
    model.actuator_gaintype[a] = int(mujoco.mjtGain.mjGAIN_FIXED)
    model.actuator_gainprm[a, :] = 0.0
    model.actuator_gainprm[a, 0] = k_a
    model.actuator_biastype[a] = int(mujoco.mjtBias.mjBIAS_AFFINE)
    model.actuator_biasprm[a, :] = 0.0
    model.actuator_biasprm[a, 1] = -k_a
    model.actuator_biasprm[a, 2] = -v_a
    model.actuator_ctrllimited[a] = 0
    return k_a, v_a


def _controls(servos: _Servos, qpos: np.ndarray, qvel: np.ndarray, tau_ff: np.ndarray | None,
              fps: float, nstep: int) -> np.ndarray:
    """(nstep, nu) actuator targets at each step time, references interpolated between frames."""
    model = servos.model
    f = qpos.shape[0]
    s = np.arange(nstep) * model.opt.timestep * fps
    i0 = np.minimum(np.floor(s).astype(int), f - 1)
    i1 = np.minimum(i0 + 1, f - 1)
    w = (s - i0)[:, None]
    lerp = lambda x: x[i0] * (1.0 - w) + x[i1] * w  # noqa: E731
    q = lerp(qpos[:, servos.qadr])
    qd = lerp(qvel[:, servos.dof])
    target = servos.gear * q + servos.kv * servos.gear * qd / servos.kp
    if tau_ff is not None:
        target += lerp(tau_ff[:, servos.dof]) * servos.share / (servos.gear * servos.kp)
    ctrl = np.zeros((nstep, model.nu))
    ctrl[:, servos.act] = target
    limited = model.actuator_ctrllimited[servos.act].astype(bool)
    if limited.any():
        rng = model.actuator_ctrlrange[servos.act[limited]]
        ctrl[:, servos.act[limited]] = np.clip(ctrl[:, servos.act[limited]], rng[:, 0], rng[:, 1])
    return ctrl


def run_rollout(prep: PreparedModel, kp: KinematicPass, qpos: np.ndarray, qvel: np.ndarray,
                tau_ff: np.ndarray | None, fps: float, settings: RolloutSettings) -> RolloutReport:
    servos = servo_model(prep, settings)
    model = servos.model
    data = mujoco.MjData(model)
    f = qpos.shape[0]
    dt = model.opt.timestep
    duration = (f - 1) / fps
    nstep = int(np.ceil(duration / dt - 1e-9))
    ctrl = _controls(servos, qpos, qvel, tau_ff if settings.feedforward else None, fps, max(nstep, 1))

    data.qpos[:] = qpos[0]
    data.qvel[:] = qvel[0]
    mujoco.mj_forward(model, data)
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)

    sim_q = np.empty((f, model.nq))
    sim_q[0] = qpos[0]
    chunk = max(1, int(round(settings.chunk_s / dt)))
    done = 0  # steps simulated
    frames_done = 1
    fall_frame = None
    wall = 0.0
    probe = mujoco.MjData(model)
    while done < nstep and fall_frame is None:
        n = min(chunk, nstep - done)
        start = time.perf_counter()
        states, _ = mj_rollout.rollout(model, data, state[None], ctrl[None, done:done + n])
        wall += time.perf_counter() - start
        states = states[0]
        # frame k sits at time k / fps = (step index + 1) * dt of the state after that step
        last = min(f - 1, int(np.floor((done + n) * dt * fps + 1e-9)))
        frames = np.arange(frames_done, last + 1)
        steps = np.clip(np.round(frames / fps / dt).astype(int) - 1 - done, 0, n - 1)
        sim_q[frames] = states[steps, 1:1 + model.nq]
        fall_frame = _first_fall(prep, probe, kp, sim_q, frames, settings)
        frames_done = last + 1
        state = states[-1].copy()
        done += n

    simulated = frames_done if fall_frame is None else fall_frame + 1
    return _report(prep, probe, kp, qpos, sim_q[:simulated], fall_frame, f, fps, done, wall)


def _body_positions(prep: PreparedModel, probe: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    out = np.empty((q.shape[0], 2, 3))
    for i, row in enumerate(q):
        probe.qpos[:] = row
        mujoco.mj_kinematics(prep.model, probe)
        out[i, 0] = probe.xpos[prep.root_body]
        out[i, 1] = probe.xpos[prep.head_body]
    return out


def _first_fall(prep: PreparedModel, probe: mujoco.MjData, kp: KinematicPass, sim_q: np.ndarray,
                frames: np.ndarray, settings: RolloutSettings) -> int | None:
    if not frames.size or not prep.has_free_root:
        return None
    sim = _body_positions(prep, probe, sim_q[frames])
    ref = kp.xpos[frames][:, [prep.root_body, prep.head_body]]
    dz = np.abs(sim[:, :, 2] - ref[:, :, 2]).max(axis=1)
    dxy = np.linalg.norm(sim[:, 0, :2] - ref[:, 0, :2], axis=1)
    bad = (dz > settings.max_height_deviation_m) | (dxy > settings.max_horizontal_deviation_m) \
        | ~np.all(np.isfinite(sim_q[frames]), axis=1)
    hit = np.flatnonzero(bad)
    return int(frames[hit[0]]) if hit.size else None


def _report(prep, probe, kp, qpos, sim_q, fall_frame, f, fps, steps, wall) -> RolloutReport:
    s = sim_q.shape[0]
    model = prep.model
    joint_dofs = prep.rot_dof.copy()
    if prep.root_dof >= 0:
        joint_dofs[prep.root_dof:prep.root_dof + 6] = False
    err = np.empty((s, model.nv))
    for i in range(s):
        mujoco.mj_differentiatePos(model, err[i], 1.0, qpos[i], sim_q[i])
    joint_err = np.abs(err[:, joint_dofs]).mean(axis=1) if joint_dofs.any() else np.zeros(s)
    sim = _body_positions(prep, probe, sim_q)
    ref = kp.xpos[:s][:, [prep.root_body, prep.head_body]]
    root_err = np.linalg.norm(sim[:, 0] - ref[:, 0], axis=1)
    dz = sim[:, :, 2] - ref[:, :, 2]
    tracked = f if fall_frame is None else fall_frame
    duration = (f - 1) / fps
    tracked_s = duration if fall_frame is None else fall_frame / fps
    summary = {
        "fell": fall_frame is not None,
        "fall_frame": fall_frame,
        "tracked_frames": tracked,
        "tracked_s": tracked_s,
        "tracked_fraction": tracked_s / duration if duration > 0 else 1.0,
        "duration_s": duration,
        "joint_error_mean_rad": float(joint_err[:tracked].mean()) if tracked else 0.0,
        "joint_error_max_rad": float(joint_err[:tracked].max()) if tracked else 0.0,
        "root_error_mean_m": float(root_err[:tracked].mean()) if tracked else 0.0,
        "root_error_max_m": float(root_err[:tracked].max()) if tracked else 0.0,
        "steps": int(steps),
        "timestep_s": float(model.opt.timestep),
        "us_per_step": wall / steps * 1e6 if steps else 0.0,
    }
    return RolloutReport(joint_err, root_err, dz[:, 0], dz[:, 1], tracked, fall_frame is not None, summary)
