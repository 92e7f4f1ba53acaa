"""The whole-body QP tracker: its contact forces, torques and assistance obey their constraints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import load, standing_qpos

from retarget.validation import RolloutSettings
from retarget.validation.prepared import prepare
from retarget.validation.tracker import WholeBodyTracker, full_mass_matrix, pyramid_edges_batch

FRICTION = 0.8


def _steps(name: str, settings: RolloutSettings, n: int = 50, push: float = 0.0):
    """n control steps holding the standing pose; `push` [rad] offsets the reference's hinges
    from the simulated pose (so that the torques work hard) and tilts it forward."""
    model = load(name)
    prep = prepare(model)
    tracker = WholeBodyTracker(prep, settings, FRICTION, 4)
    data = mujoco.MjData(tracker.model)
    q0 = standing_qpos(model)
    data.qpos[:] = q0
    ref = q0.copy()
    hinge_q = [int(model.jnt_qposadr[j]) for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    ref[hinge_q] += push
    zero = np.zeros(model.nv)
    out = []
    for _ in range(n):
        mujoco.mj_step1(tracker.model, data)
        out.append((tracker.control(data, ref, zero, zero), data.qfrc_applied.copy()))
        mujoco.mj_step2(tracker.model, data)
    return prep, tracker, out


@pytest.mark.parametrize("name", ["humanoid", "mujoco_humanoid"])
@pytest.mark.parametrize("push", [0.0, 0.5])
def test_contact_forces_are_in_the_friction_cone_and_torques_in_their_limits(name, push):
    prep, tracker, out = _steps(name, RolloutSettings(), push=push)
    weight = prep.mass_kg * prep.gravity_m_s2
    saw_contacts = False
    for step, applied in out:
        assert step.solved
        if len(step.contact_force):
            saw_contacts = True
            normal = np.einsum("kd,kd->k", step.contact_force, step.contact_frame[:, 0])
            tangent = step.contact_force - normal[:, None] * step.contact_frame[:, 0]
            assert np.all(normal >= -1e-9 * weight)  # unilateral: the floor only pushes [N]
            assert np.all(np.linalg.norm(tangent, axis=1) <= step.friction * normal + 1e-9 * weight)
            assert np.all(step.friction <= FRICTION)
            assert np.all(step.contact_frame[:, 0, 2] > 0.99)  # normals point up, out of the floor
        act = tracker.act
        assert np.all(step.tau[act] >= prep.torque_lo[act] - 1e-9)  # N m
        assert np.all(step.tau[act] <= prep.torque_hi[act] + 1e-9)
        assert np.array_equal(applied[act], step.tau[act])
    assert saw_contacts


def test_hard_reference_drives_some_actuator_to_its_limit_and_no_further():
    # a reference 0.5 rad away on every hinge asks for more torque than the knees and hips have
    prep, tracker, out = _steps("humanoid", RolloutSettings(), push=0.5, n=5)
    ratios = [tracker.torque_ratio(step.tau) for step, _ in out]
    assert max(ratios) == pytest.approx(1.0, abs=1e-6)


def test_assistance_off_means_exactly_zero_root_wrench():
    prep, tracker, out = _steps("humanoid", RolloutSettings(assist=False), push=0.5)
    root = slice(prep.root_dof, prep.root_dof + 6)
    for step, applied in out:
        assert np.all(step.root_wrench == 0.0)
        assert np.all(applied[root] == 0.0)


def test_assistance_on_helps_a_reference_the_feet_cannot_reach():
    # reference 0.3 m above the standing pose: only the assistance can lift the body there
    model = load("humanoid")
    prep = prepare(model)
    tracker = WholeBodyTracker(prep, RolloutSettings(assist=True), FRICTION, 4)
    data = mujoco.MjData(tracker.model)
    q0 = standing_qpos(model)
    data.qpos[:] = q0
    ref = q0.copy()
    ref[2] += 0.3
    zero = np.zeros(model.nv)
    mujoco.mj_step1(tracker.model, data)
    step = tracker.control(data, ref, zero, zero)
    assert step.root_wrench[2] > 0.0  # pushes up [N]
    assert np.array_equal(data.qfrc_applied[prep.root_dof : prep.root_dof + 6], step.root_wrench)


def test_pyramid_edges_lie_on_the_cone():
    rng = np.random.default_rng(3)
    frames = np.linalg.qr(rng.normal(size=(5, 3, 3)))[0].transpose(0, 2, 1)
    mu = rng.uniform(0.2, 1.5, 5)
    edges = pyramid_edges_batch(frames, mu, 6)
    normal = np.einsum("kd,kde->ke", frames[:, 0], edges)
    tangent = np.linalg.norm(edges - normal[:, None, :] * frames[:, 0, :, None], axis=1)
    assert np.allclose(np.linalg.norm(edges, axis=1), 1.0, atol=1e-12)
    assert np.allclose(tangent, mu[:, None] * normal, atol=1e-12)


@pytest.mark.parametrize("name", ["humanoid", "mujoco_humanoid"])
@pytest.mark.parametrize("assist", [False, True])
def test_qp_equals_the_explicit_elimination_of_the_accelerations(name, assist):
    # the QP written out as the module doc states it: qacc = B x + c, B = M^-1 [G, S^T, R^T],
    # cost sum W_i (qacc_i - a_des_i)^2 + sum_t w_t |J_t qacc - r_t|^2 (stance contacts, free
    # feet) + regularisation; the tracker assembles it through P = M^-1 W M^-1 + K^T W_t K
    # instead, which must give the same H and f
    model = load(name)
    prep = prepare(model)
    settings = RolloutSettings(assist=assist, com_weight=10.0)  # the balance task on
    tracker = WholeBodyTracker(prep, settings, FRICTION, 4)
    data = mujoco.MjData(tracker.model)
    q0 = standing_qpos(model)
    data.qpos[:] = q0
    data.qpos[2] -= 0.003  # 3 mm into the floor: every sole geom touches it
    rng = np.random.default_rng(7)
    data.qvel[:] = rng.normal(0.0, 0.3, model.nv)  # velocity terms (bias, Jdot v) matter
    ref = q0.copy()
    ref[7:] += rng.normal(0.0, 0.2, model.nq - 7)
    v_ref, a_ref = rng.normal(0.0, 0.5, model.nv), rng.normal(0.0, 1.0, model.nv)
    mujoco.mj_step1(tracker.model, data)
    qp = tracker.build_qp(data, ref, v_ref, a_ref)
    assert qp.ok

    nv, nc = model.nv, len(qp.contact_pos)
    assert nc >= 4
    # stance: the contact point carried on its body into the reference pose is on the floor there
    ref_data = mujoco.MjData(tracker.model)
    ref_data.qpos[:] = ref
    mujoco.mj_kinematics(tracker.model, ref_data)
    stance = np.zeros(nc, bool)
    for k in range(nc):
        b = int(qp.contact_body[k])
        local = data.xmat[b].reshape(3, 3).T @ (qp.contact_pos[k] - data.xpos[b])
        stance[k] = (ref_data.xpos[b] + ref_data.xmat[b].reshape(3, 3) @ local)[2] <= settings.lift_height_m
    assert np.array_equal(qp.stance, stance)  # (the noisy reference lifts some soles: both kinds occur)
    M = np.zeros((nv, nv))
    full_mass_matrix(tracker.model, data, M)
    # both models integrate implicitly (implicitfast, or Euler with its implicit damping)
    M += np.diag(tracker.model.opt.timestep * tracker.model.dof_damping)
    edges = pyramid_edges_batch(qp.contact_frame, qp.friction, 4)
    jacs, jdots = [], []
    for k in range(nc):
        jac, jdot = np.zeros((3, nv)), np.zeros((3, nv))
        mujoco.mj_jac(tracker.model, data, jac, None, qp.contact_pos[k], int(qp.contact_body[k]))
        mujoco.mj_jacDot(tracker.model, data, jdot, None, qp.contact_pos[k], int(qp.contact_body[k]))
        jacs.append(jac)
        jdots.append(jdot)
    G_lambda = np.hstack([jacs[k].T @ edges[k] for k in range(nc)])
    act, root = tracker.act, np.arange(prep.root_dof, prep.root_dof + 6)
    selected = np.concatenate([act, root]) if assist else act
    G = np.hstack([G_lambda, np.eye(nv)[:, selected]])
    B = np.linalg.solve(M, G)
    c = np.linalg.solve(M, data.qfrc_passive - data.qfrc_bias)
    err = np.zeros(nv)
    mujoco.mj_differentiatePos(tracker.model, err, 1.0, data.qpos, ref)
    a_des = a_ref + tracker.kp * err + tracker.kd * (v_ref - data.qvel)
    W = np.diag(np.diag(M) * tracker.weight_scale)
    held = np.flatnonzero(stance)
    rows = [jacs[k] for k in held]
    goals = [-(jdots[k] @ data.qvel) - 2 * np.pi * settings.contact_damping_hz * (jacs[k] @ data.qvel) for k in held]
    weights = [np.full(3, 2.0 * settings.contact_weight * prep.mass_kg) for _ in held]
    # a foot without a stance contact follows the reference foot (held still) in the world
    omega = 2 * np.pi * settings.foot_frequency_hz
    for side, foot in enumerate(prep.feet):
        if np.any(tracker.body_side[qp.contact_body[held]] == side):
            continue
        jp, jr, dp, dr = (np.zeros((3, nv)) for _ in range(4))
        mujoco.mj_jacBody(tracker.model, data, jp, jr, foot)
        mujoco.mj_jacDot(tracker.model, data, dp, dr, data.xpos[foot], foot)
        e_pos = ref_data.xpos[foot] - data.xpos[foot]
        e_rot = np.zeros(3)
        mujoco.mju_subQuat(e_rot, ref_data.xquat[foot], data.xquat[foot])
        e_rot = data.xmat[foot].reshape(3, 3) @ e_rot
        J6, Jd6 = np.vstack([jp, jr]), np.vstack([dp, dr])
        e6 = np.concatenate([e_pos, e_rot])
        low = tracker.still_targets(ref).foot_low[side]
        if low <= settings.lift_height_m:
            e6[2] -= settings.lift_height_m
        rows.append(J6)
        goals.append(omega**2 * e6 + 2 * settings.damping_ratio * omega * (0 - J6 @ data.qvel) - Jd6 @ data.qvel)
        size = tracker.foot_size[side]
        weights.append(2.0 * settings.foot_weight * prep.mass_kg * np.array([1, 1, 1, size**2, size**2, size**2]))
    Jt, rt, wt = np.vstack(rows), np.concatenate(goals), np.concatenate(weights)
    H = 2.0 * B.T @ W @ B + (Jt @ B).T @ np.diag(wt) @ (Jt @ B)
    f = 2.0 * B.T @ W @ (c - a_des) + (Jt @ B).T @ np.diag(wt) @ (Jt @ c - rt)
    nl = 4 * nc
    reg = 2.0 * settings.force_weight / prep.mass_kg
    E = np.zeros((3 * nc, nl))
    for k in range(nc):
        E[3 * k : 3 * k + 3, 4 * k : 4 * k + 4] = edges[k]
    H[:nl, :nl] += reg * E.T @ E
    # balance: the net external force (sum of the contact forces, plus the assistance force)
    # is m a_com; it costs com_weight / m |F - m (a_com_des - g)|^2 with a PD on the centre of
    # mass towards the reference pose's (held still: no feedforward)
    mujoco.mj_subtreeVel(tracker.model, data)
    mujoco.mj_comPos(tracker.model, ref_data)
    omega_c = 2 * np.pi * settings.com_frequency_hz
    a_com = omega_c**2 * (ref_data.subtree_com[0] - data.subtree_com[0]) - (
        2 * settings.damping_ratio * omega_c * data.subtree_linvel[0]
    )
    F_des = prep.mass_kg * (a_com - tracker.model.opt.gravity)
    N = np.zeros((3, G.shape[1]))
    N[:, :nl] = E.reshape(nc, 3, nl).sum(axis=0)
    if assist:
        N[:, -6:-3] = np.eye(3)  # the assistance's force on the root (world)
    H += 2 * settings.com_weight / prep.mass_kg * N.T @ N
    f -= 2 * settings.com_weight / prep.mass_kg * N.T @ F_des
    diag = np.full(G.shape[1], reg)
    if assist:
        diag[-6:] = 2.0 * settings.assist_weight / prep.mass_kg * np.array([1, 1, 1] + [prep.com_height_m**-2] * 3)
    H += np.diag(diag)

    assert qp.H.shape == H.shape
    assert np.allclose(qp.H, H, rtol=1e-9, atol=1e-9 * np.abs(H).max())
    assert np.allclose(qp.f, f, rtol=1e-9, atol=1e-9 * np.abs(f).max())
    assert np.array_equal(qp.lower[:nl], np.zeros(nl))  # lambda >= 0
    assert np.array_equal(qp.lower[nl : nl + act.size], prep.torque_lo[act])
    assert np.array_equal(qp.upper[nl : nl + act.size], prep.torque_hi[act])
