"""The differentiator and the contact-supported residual."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import FPS, load, planted, standing

from retarget.validation import ValidationConfig
from retarget.validation.dynamic import dynamic_checks, smooth_derivatives
from retarget.validation.kinematic import kinematic_pass
from retarget.validation.prepared import actuator_limits, prepare


def test_derivatives_of_a_sine_hinge():
    fps = 120.0
    t = np.arange(240) / fps
    q = 0.5 * np.sin(2 * np.pi * t)
    dq = np.diff(q)[:, None]
    vel, acc = smooth_derivatives(dq, fps, 0.15, 3)
    inner = slice(20, -20)
    w = 2 * np.pi
    assert np.max(np.abs(vel[inner, 0] - 0.5 * w * np.cos(w * t[inner]))) < 0.01 * 0.5 * w
    assert np.max(np.abs(acc[inner, 0] + 0.5 * w**2 * np.sin(w * t[inner]))) < 0.02 * 0.5 * w**2


def test_free_root_spinning_through_pi_has_constant_angular_velocity():
    model = load("humanoid")
    fps, rate = 60.0, 3.0  # rad/s about z, passing through +-pi (quaternion sign flips)
    t = np.arange(120) / fps
    qpos = np.tile(standing(model)[0], (len(t), 1))
    half = 0.5 * rate * t
    quat = np.stack([np.cos(half), 0 * t, 0 * t, np.sin(half)], axis=1)
    quat[t * rate > np.pi] *= -1.0  # same rotations, other hemisphere
    qpos[:, 3:7] = quat
    kp = kinematic_pass(prepare(model), qpos)
    vel, acc = smooth_derivatives(kp.dq, fps, 0.15, 3)
    assert np.allclose(vel[:, 5], rate, atol=1e-6)
    assert np.allclose(acc[:, 3:6], 0.0, atol=1e-5)


@pytest.mark.parametrize("frames", [1, 2, 3])
def test_short_clips_give_finite_derivatives(frames):
    vel, acc = smooth_derivatives(np.ones((frames - 1, 4)), 30.0, 0.15, 3)
    assert vel.shape == acc.shape == (frames, 4)
    assert np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))


def test_one_foot_stance_is_supported_by_that_foot():
    model = load("humanoid")
    qpos = standing(model)
    contacts = planted()
    contacts[:, 0] = False  # left foot not planted: the right must carry the weight alone
    prep = prepare(model)
    kp = kinematic_pass(prep, qpos)
    # lift the left foot's points out of reach so that only the right one can push
    left = prep.point_side == 0
    kp.points[:, left, 2] += 0.5
    report = dynamic_checks(prep, kp, qpos, FPS, contacts, ValidationConfig().dynamic)
    # the centre of mass is between the feet, not over the right sole: a torque is left over
    assert report.summary["residual_force_median"] < 0.05
    assert report.summary["residual_torque_median"] > 0.02
    assert report.support_force_n[0] > 0.5 * prep.mass_kg * prep.gravity_m_s2


def test_actuator_limits_of_motors_and_servos():
    lo, hi, actuated = actuator_limits(load("mujoco_humanoid"))
    model = load("mujoco_humanoid")
    knee = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "knee_right")]
    assert (lo[knee], hi[knee]) == (-80.0, 80.0)  # gear 80 x ctrlrange [-1, 1]
    assert not actuated[:6].any()
    model = load("humanoid")
    lo, hi, actuated = actuator_limits(model)
    knee = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "left_knee")]
    assert (lo[knee], hi[knee]) == (-300.0, 300.0)  # forcerange
    assert actuated.sum() == model.nu


def test_actuator_limits_of_a_servo_come_from_the_joints_actuatorfrcrange():
    # a position servo (kp 500, no forcerange) whose joint caps the total actuator force at
    # 88 N m, as Unitree G1 declares its motors; the free hinge's servo stays unbounded
    model = mujoco.MjModel.from_xml_string(
        """<mujoco><worldbody><body><freejoint/><geom size="0.1"/>
        <body><joint name="capped" actuatorfrcrange="-88 88"/><geom size="0.05"/></body>
        <body><joint name="free_hinge"/><geom size="0.05"/></body></body></worldbody>
        <actuator><position joint="capped" kp="500" ctrlrange="-1 1"/>
        <position joint="free_hinge" kp="500" ctrlrange="-1 1"/></actuator></mujoco>"""
    )
    lo, hi, actuated = actuator_limits(model)
    assert (lo[6], hi[6]) == (-88.0, 88.0)
    assert (lo[7], hi[7]) == (-np.inf, np.inf)
    assert actuated[6:].all() and not actuated[:6].any()
