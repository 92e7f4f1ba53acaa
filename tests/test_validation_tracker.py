"""The whole-body QP tracker: its contact forces, torques and assistance obey their constraints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import load, standing_qpos

from retarget.validation import RolloutSettings
from retarget.validation.prepared import prepare
from retarget.validation.tracker import WholeBodyTracker, pyramid_edges_batch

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
        out.append((tracker.control(data, ref, zero, zero, np.array([True, True])), data.qfrc_applied.copy()))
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
    step = tracker.control(data, ref, zero, zero, np.array([True, True]))
    assert step.root_wrench[2] > 0.0  # pushes up [N]
    assert np.array_equal(data.qfrc_applied[prep.root_dof:prep.root_dof + 6], step.root_wrench)


def test_pyramid_edges_lie_on_the_cone():
    rng = np.random.default_rng(3)
    frames = np.linalg.qr(rng.normal(size=(5, 3, 3)))[0].transpose(0, 2, 1)
    mu = rng.uniform(0.2, 1.5, 5)
    edges = pyramid_edges_batch(frames, mu, 6)
    normal = np.einsum("kd,kde->ke", frames[:, 0], edges)
    tangent = np.linalg.norm(edges - normal[:, None, :] * frames[:, 0, :, None], axis=1)
    assert np.allclose(np.linalg.norm(edges, axis=1), 1.0, atol=1e-12)
    assert np.allclose(tangent, mu[:, None] * normal, atol=1e-12)
