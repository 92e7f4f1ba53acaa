"""Self-penetration and skate details."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import FPS, load, planted, standing

from retarget.validation import ValidationConfig
from retarget.validation.kinematic import kinematic_checks, kinematic_pass
from retarget.validation.prepared import prepare

ARMS = """
<mujoco><worldbody><geom type="plane" size="2 2 .1"/>
  <body name="torso" pos="0 0 1"><freejoint/><geom type="capsule" fromto="0 0 0 0 0 .4" size=".05"/>
    <body name="arm_left" pos="0 .15 .3"><joint name="l" type="hinge" axis="1 0 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 -.4" size=".04"/></body>
    <body name="arm_right" pos="0 -.15 .3"><joint name="r" type="hinge" axis="1 0 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 -.4" size=".04"/></body>
    <body name="foot_left" pos="0 .1 -.5"><geom type="box" size=".1 .05 .02"/></body>
    <body name="foot_right" pos="0 -.1 -.5"><geom type="box" size=".1 .05 .02"/></body>
  </body></worldbody></mujoco>"""


def test_sibling_arms_crossing_count_as_self_penetration():
    model = mujoco.MjModel.from_xml_string(ARMS)
    prep = prepare(model)
    qpos = np.tile(model.qpos0, (3, 1))
    qpos[:, 2] = 1.0
    qpos[1, 7] = -0.6  # left arm swings toward -y, into the right one
    qpos[1, 8] = 0.6
    kp = kinematic_pass(prep, qpos)
    assert kp.self_depth[0] == 0.0 and kp.self_depth[2] == 0.0
    assert kp.self_depth[1] > 0.01


def test_parent_child_overlap_is_not_self_penetration():
    model = load("humanoid")  # the thighs sit inside the pelvis capsule by design
    prep = prepare(model)
    kp = kinematic_pass(prep, standing(model, 2))
    assert np.all(kp.self_depth == 0.0)


def test_ankle_pitching_in_place_skates_the_sole():
    """Pitching about the ankle (not about the edge on the floor) drags the sole's contact point."""
    model = load("humanoid")
    prep = prepare(model)
    qpos = standing(model, 30)
    ankle = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "right_ankle_flexion")
    adr = model.jnt_qposadr[ankle]
    qpos[:, adr] = np.linspace(0.0, 0.3, 30)
    kin = kinematic_checks(prep, kinematic_pass(prep, qpos), qpos, FPS, planted(30), ValidationConfig().kinematic)
    assert kin.skate_cm_s[1:-1, 1].max() > 1.0
    assert np.all(kin.skate_cm_s[:, 0] == 0.0)  # the other foot does not move


def test_skate_is_evaluated_inside_contact_phases_only():
    model = load("humanoid")
    prep = prepare(model)
    qpos = standing(model, 10)
    contacts = planted(10)
    contacts[5] = False
    kin = kinematic_checks(prep, kinematic_pass(prep, qpos), qpos, FPS, contacts, ValidationConfig().kinematic)
    expected = np.array([0, 1, 1, 1, 0, 0, 0, 1, 1, 0], bool)
    assert np.array_equal(kin.skate_evaluated[:, 0], expected)


@pytest.mark.parametrize("frames", [1, 2])
def test_tiny_clips(frames):
    model = load("humanoid")
    prep = prepare(model)
    qpos = standing(model, frames)
    kin = kinematic_checks(prep, kinematic_pass(prep, qpos), qpos, FPS, planted(frames), ValidationConfig().kinematic)
    assert kin.summary["skate_frames"] == 0
    assert kin.summary["max_body_speed_m_s"] == 0.0
