"""`run --validate` and `validate` on a target loaded as the run loads it, with the run's map."""

from __future__ import annotations

import json

import pytest
from retarget_cli.main import main

from retarget.resources import skeleton_path

FLOOR = '<geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="2"/>'


@pytest.fixture()
def bare_model(tmp_path):
    """The bundled humanoid without its free joint and without a floor (as most robot files come)."""
    text = skeleton_path("humanoid.xml").read_text()
    assert FLOOR in text and '<freejoint name="root"/>' in text
    path = tmp_path / "bare.xml"
    path.write_text(text.replace(FLOOR, "").replace('<freejoint name="root"/>', ""))
    return path


def test_run_validate_and_validate_agree_on_a_bare_model(repo_dir, tmp_path, bare_model, capsys):
    clip = repo_dir / "tests" / "data" / "walk01_fk" / "walk01.bvh"
    out = tmp_path / "walk.npz"
    code = main(["run", str(clip), "--target", str(bare_model), "-o", str(out), "--validate", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert out.is_file() and code in (0, 1)
    assert summary["validation"]["verdict"] in ("pass", "fail")  # it ran: free joint and floor added
    assert summary["target"]["free_joint_added"] is True
    assert main(["validate", str(out), "--json", "--no-rollout"]) in (0, 1)
    report = json.loads(capsys.readouterr().out)
    assert report["input"]["floor_added"] is True and report["input"]["free_joint_added"] is True
    assert report["feet"] == ["left_foot", "right_foot"]


def test_validate_uses_the_map(repo_dir, tmp_path, bare_model, capsys):
    clip = repo_dir / "tests" / "data" / "walk01_fk" / "walk01.bvh"
    out = tmp_path / "walk.npz"
    assert main(["run", str(clip), "--target", str(bare_model), "-o", str(out), "--json"]) == 0
    capsys.readouterr()
    user = tmp_path / "map.toml"
    user.write_text('extends = "cmu"\n[target]\nleft_ankle = "left_shin"\n')
    main(["validate", str(out), "--map", str(user), "--json", "--no-rollout"])
    assert json.loads(capsys.readouterr().out)["feet"] == ["left_shin", "right_foot"]


def test_a_validation_that_cannot_run_keeps_the_result(repo_dir, tmp_path, bare_model, capsys, monkeypatch):
    import retarget.validation as validation
    from retarget.errors import ModelError

    def cannot(*args, **kwargs):
        raise ModelError("no feet found (stand-in for any validation input error)")

    monkeypatch.setattr(validation, "validate_result", cannot)
    clip = repo_dir / "tests" / "data" / "walk01_fk" / "walk01.bvh"
    out = tmp_path / "walk.npz"
    code = main(["run", str(clip), "--target", str(bare_model), "-o", str(out), "--validate", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert out.is_file() and code == 1  # the finished result is written, the failure reported
    assert summary["validation"] == {
        "verdict": "error",
        "error": "no feet found (stand-in for any validation input error)",
    }
