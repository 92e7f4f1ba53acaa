"""retarget.roles.mapfile: every key of a --map file checked, the error naming the file and key."""

from __future__ import annotations

import pytest

from retarget.errors import JointMapError
from retarget.jointmap import load_convention


@pytest.mark.parametrize(
    "text, key",
    [
        ('namespace = "mixamorig(\\\\d"\n', "namespace is not a valid regular expression"),
        ("namespace = 3\n", "namespace must be a regular expression string"),
        ("name = 1\n", "name must be a string"),
        ('extends = ["cmu"]\n', "extends must be a string"),
        ("known = [1, 2]\n", "known: expected a joint name"),
        ('colour = "red"\n', "unknown key(s) colour"),
        ('roles = "Hips"\n', "[roles] must be a table"),
        ("[roles]\nleft_wrist = []\n", "roles.left_wrist: expected a joint name"),
        ("[target]\nleft_knee = 3\n", "target.left_knee must be an MJCF body name"),
        ('[target]\nelbow_left = "x"\n', "[target]: unknown key(s) elbow_left"),
        ("[target]\nsolver = 3\n", "target.solver must be a table"),
        ("[target.solver]\njoints = [1]\n", "target.solver.joints must be a table"),
        ("[target.solver]\nlimits = {}\n", "target.solver: unknown key(s) limits"),
        ("[target.solver.joints]\nknee = 5\n", "target.solver.joints.knee must be a table"),
        (
            '[target.solver.joints]\nknee = { reach_deg = "wide" }\n',
            "target.solver.joints.knee.reach_deg must be [lo, hi]",
        ),
        ("[target.solver.joints]\nknee = { reach_deg = [1, 2, 3] }\n", "knee.reach_deg must be [lo, hi]"),
        ("[target.solver.joints]\nknee = { reach_deg = [true, 2] }\n", "knee.reach_deg must be [lo, hi]"),
        ("[target.solver.joints]\nknee = { comfort_m = -1 }\n", "knee.comfort_m must be a distance >= 0"),
        ('[target.solver.joints]\nknee = { comfort_m = "near" }\n', "knee.comfort_m must be a distance >= 0"),
        ("[target.solver.joints]\nknee = { stiffness = 2 }\n", "knee: unknown key(s) stiffness"),
        ('[target.effectors]\nleft_elbow = "site"\n', "target.effectors: unknown key(s) left_elbow"),
        ("[target.effectors]\nhead = 1\n", "target.effectors.head must be a site or body name"),
    ],
)
def test_schema_violation_is_one_line_naming_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(JointMapError) as info:
        load_convention(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and key in message and "\n" not in message


def test_a_valid_file_passes(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text(
        'name = "ok"\nnamespace = "rig\\\\d*"\nknown = ["A"]\n[roles]\npelvis = ["Hips", "Root"]\n'
        '[target]\npelvis = "pelvis"\n[target.effectors]\nhead = "head_top"\n'
        "[target.solver.joints]\nknee = { reach_deg = [5, 150.5], comfort_m = 0.02 }\n"
    )
    convention = load_convention(path)
    assert convention.namespace == "rig\\d*" and convention.roles["pelvis"] == ("Hips", "Root")
    assert convention.stated == ("pelvis",)
