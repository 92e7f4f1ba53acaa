"""Motors turned into PD servos for the rollout."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import load

from retarget.validation import RolloutSettings
from retarget.validation.prepared import prepare
from retarget.validation.rollout import servo_model


def test_motors_become_force_limited_servos():
    model = load("mujoco_humanoid")
    settings = RolloutSettings()
    servos = servo_model(prepare(model), settings)
    m = servos.model
    a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "knee_right")
    gear = model.actuator_gear[a, 0]
    # joint stiffness = torque limit / saturation angle
    assert m.actuator_gainprm[a, 0] * gear**2 == pytest.approx(80.0 / settings.motor_saturation_rad)
    assert m.actuator_biasprm[a, 1] == -m.actuator_gainprm[a, 0]
    assert m.actuator_forcelimited[a] and tuple(m.actuator_forcerange[a]) == (-1.0, 1.0)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER  # the caller's model is untouched
    assert model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
    assert len(servos.act) == model.nu


def test_position_servos_are_kept():
    model = load("humanoid")
    servos = servo_model(prepare(model), RolloutSettings())
    assert np.array_equal(servos.model.actuator_gainprm, model.actuator_gainprm)
    assert servos.model.opt.integrator == model.opt.integrator
    assert np.array_equal(servos.kp, model.actuator_gainprm[servos.act, 0])
