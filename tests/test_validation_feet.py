"""Finding the feet of a target model."""

from __future__ import annotations

import shutil

import mujoco
import pytest
from validation_cases import MODELS, load

from retarget.errors import JointMapError, ModelError, UnknownNameError
from retarget.validation.feet import find_feet, foot_by_name, roles_from_sidecar
from retarget.validation.inputs import target_roles


@pytest.mark.parametrize(
    "names, left, right",
    [
        (("pelvis", "left_foot", "right_foot"), 1, 2),
        (("pelvis", "foot_left", "foot_right"), 1, 2),
        (("Hips", "LeftFoot", "RightFoot"), 1, 2),
        (("Hips", "Foot_L", "Foot_R", "Toes_L"), 1, 2),
        (("Hips", "l_ankle", "r_ankle"), 1, 2),
        (("Hips", "mixamorig:LeftToeBase", "R_Toe"), 1, 2),
        (("root", "lfoot", "rfoot"), 1, 2),  # a side letter glued to the part (CMU ASF)
        (("Hips", "LeftLeg", "Spine", "pelvis", "Spine1"), None, None),  # no foot part named
        (("Hips", "foot", "toe"), None, None),  # no side
    ],
)
def test_foot_by_name(names, left, right):
    assert foot_by_name(names, "left") == left
    assert foot_by_name(names, "right") == right


def test_foot_by_name_takes_the_foot_nearest_the_root():
    # toe_l hangs below foot_l but comes first in the list
    names, depths = ("hips", "toe_l", "foot_l", "foot_r"), (0, 2, 1, 1)
    assert foot_by_name(names, "left") == 1
    assert foot_by_name(names, "left", depths) == 2


def _names(model, ids):
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in ids]


def test_both_bundled_models():
    assert _names(load("humanoid"), find_feet(load("humanoid"))) == ["left_foot", "right_foot"]
    assert _names(load("mujoco_humanoid"), find_feet(load("mujoco_humanoid"))) == ["foot_left", "foot_right"]


def test_roles_win_over_names():
    model = load("humanoid")
    left, right = find_feet(model, {"left_ankle": "left_shin", "right_ankle": "right_shin"})
    assert _names(model, (left, right)) == ["left_shin", "right_shin"]
    with pytest.raises(UnknownNameError, match="valid"):
        find_feet(model, {"left_ankle": "nope"})


def test_sidecar_roles():
    assert roles_from_sidecar(MODELS["humanoid"]).get("left_ankle") == "left_foot"
    assert roles_from_sidecar(None) == {}


LEGS = """
<mujoco><worldbody><geom type="plane" size="1 1 .1"/>
  <body name="a" pos="0 0 1"><freejoint/><geom size=".1"/>
    <body name="b" pos="0 .1 -.5"><joint type="hinge"/><geom type="capsule" fromto="0 0 0 0 0 -.4" size=".05"/></body>
    <body name="c" pos="0 -.1 -.5"><joint type="hinge"/><geom type="capsule" fromto="0 0 0 0 0 -.4" size=".05"/></body>
  </body></worldbody></mujoco>"""


def test_unnamed_legs_found_by_geometry_left_is_plus_y():
    model = mujoco.MjModel.from_xml_string(LEGS)
    assert _names(model, find_feet(model)) == ["b", "c"]


def test_no_feet_is_a_model_error():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="a"><freejoint/><geom size=".1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ModelError, match="no feet"):
        find_feet(model)


BROKEN_SIDECARS = {
    "not TOML": "[roles\nleft_ankle = 'left_foot'\n",
    "roles not a table": "roles = 'left_foot'\n",
    "unknown role": "[roles]\nleft_heel_bone = 'left_foot'\n",
}


@pytest.mark.parametrize("text", BROKEN_SIDECARS.values(), ids=BROKEN_SIDECARS.keys())
def test_broken_sidecar_is_an_error_naming_it(tmp_path, text):
    model_path = tmp_path / "humanoid.xml"
    shutil.copy(MODELS["humanoid"], model_path)
    (tmp_path / "humanoid.toml").write_text(text, encoding="utf-8")
    with pytest.raises(JointMapError, match="humanoid.toml"):
        roles_from_sidecar(model_path)
    # The roles validation uses: the broken file is reported, not replaced by feet from geometry.
    with pytest.raises(JointMapError, match="humanoid.toml"):
        target_roles(load("humanoid"), model_path)


def test_model_without_sidecar_has_no_sidecar_roles(tmp_path):
    model_path = tmp_path / "humanoid.xml"
    shutil.copy(MODELS["humanoid"], model_path)
    assert roles_from_sidecar(model_path) == {}
    # the model's own roles (inferred, amended by the bundled sidecar of the same stem)
    roles = target_roles(load("humanoid"), model_path)
    assert (roles["left_ankle"], roles["right_ankle"]) == ("left_foot", "right_foot")
