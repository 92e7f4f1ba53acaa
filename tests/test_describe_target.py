"""`retarget inspect MODEL`: the description of a target."""

from __future__ import annotations

import json

import pytest
from retarget_cli.main import main
from robot_models import require

from retarget.resources import skeleton_path
from retarget.roles.describe import describe_target, format_target


def test_bundled_humanoid(capsys):
    info = describe_target(skeleton_path("humanoid.xml"))
    # skeletons/humanoid.toml: "1.75 m, 72 kg, free root + 33 hinges".
    assert info["dof"] == 33 and info["joints"] == {"free": 1, "hinge": 33}
    assert info["mass_kg"] == pytest.approx(72.0, abs=0.05)  # "72 kg", rounded
    assert info["height_m"] == pytest.approx(1.75, abs=0.03)
    assert info["feet"] == ["left_foot", "right_foot"]
    roles = {row["role"]: row for row in info["roles"]}
    assert roles["left_hip"]["joints"] == ["left_hip_flexion", "left_hip_abduction", "left_hip_rotation"]
    assert roles["left_hip"]["evidence"].startswith("given in")  # the bundled sidecar names it
    assert info["effectors"]["head"] == {
        "body": "head",
        "point_m": [0.0, 0.0, 0.15],
        "evidence": info["effectors"]["head"]["evidence"],
    }
    text = format_target(info)
    assert "feet       left_foot (left), right_foot (right)" in text
    assert main(["inspect", str(skeleton_path("humanoid.xml")), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dof"] == 33


def test_g1_inspect_text(capsys):
    assert main(["inspect", str(require("g1"))]) == 0
    out = capsys.readouterr().out
    assert "left_hip        left_hip_pitch_link" in out
    assert "[left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint]" in out
    assert "head            torso_link + (0.000, 0.000," in out
    assert "dof        29 " in out  # G1: 29 actuated hinges on a floating base
