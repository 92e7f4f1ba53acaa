"""`retarget validate` end to end: exit codes, JSON, plot."""

from __future__ import annotations

import json

import numpy as np
import pytest
from retarget_cli.main import main
from validation_cases import load, standing, write_result


def test_standing_result_passes(tmp_path, capsys):
    path = write_result(tmp_path, "humanoid")
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "verdict: pass" in out and "rollout" in out


def test_failing_result_exits_1_and_writes_json(tmp_path, capsys):
    model = load("mujoco_humanoid")
    qpos = standing(model, 60)
    qpos[:, 2] -= 0.1
    path = write_result(tmp_path, "mujoco_humanoid", qpos)
    report = tmp_path / "out" / "report.json"
    assert main(["validate", str(path), "--json", "-o", str(report), "--no-rollout"]) == 1
    printed = json.loads(capsys.readouterr().out)
    assert printed["verdict"] == "fail" and "floor_penetration" in printed["failed"]
    assert json.loads(report.read_text())["verdict"] == "fail"
    assert printed["rollout"] is None
    assert not list(report.parent.glob(".*"))  # no temporary file left behind


def test_target_override_with_another_nq_is_one_line_exit_2(tmp_path, capsys, repo_dir):
    path = write_result(tmp_path, "humanoid")
    assert main(["validate", str(path), "--target", str(repo_dir / "skeletons" / "mujoco_humanoid.xml")]) == 2
    err = capsys.readouterr().err
    assert "nq=28" in err and len(err.strip().splitlines()) == 1


def test_target_override_with_same_model(tmp_path, repo_dir):
    path = write_result(tmp_path, "humanoid")
    assert main(["validate", str(path), "--target", str(repo_dir / "skeletons" / "humanoid.xml"), "--no-rollout"]) == 0


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda d: d / "missing.npz", "no such result file"),
        (lambda d: (np.savez(d / "other.npz", a=np.zeros(3)), d / "other.npz")[1], "not a retarget result"),
        (
            lambda d: ((d / "clip.mcap").write_bytes(b"\x89MCAP0\r\n"), d / "clip.mcap")[1],
            "MCAP result is not supported",
        ),
        (lambda d: ((d / "clip.bvh").write_text("HIERARCHY"), d / "clip.bvh")[1], "expected a retarget result"),
    ],
)
def test_bad_inputs_are_one_line_exit_2(tmp_path, capsys, make, words):
    assert main(["validate", str(make(tmp_path))]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1


def test_bad_config_is_exit_2(tmp_path, capsys):
    path = write_result(tmp_path, "humanoid")
    config = tmp_path / "bad.toml"
    config.write_text("[kinematic]\nnope = 1\n")
    assert main(["validate", str(path), "--config", str(config)]) == 2
    assert "nope" in capsys.readouterr().err


def test_missing_target_model_names_the_option(tmp_path, capsys):
    from dataclasses import replace

    from retarget.result import load_npz, save_npz

    path = write_result(tmp_path, "humanoid")
    save_npz(path, replace(load_npz(path), target_model="/nowhere/robot.xml"))
    assert main(["validate", str(path)]) == 2
    assert "--target" in capsys.readouterr().err


def test_plot_writes_a_png(tmp_path):
    pytest.importorskip("matplotlib")
    path = write_result(tmp_path, "humanoid")
    assert main(["validate", str(path), "--plot", str(tmp_path / "plots"), "--no-rollout"]) == 0
    png = tmp_path / "plots" / "result.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    single = tmp_path / "fig.png"
    assert main(["validate", str(path), "--plot", str(single)]) == 0
    assert single.stat().st_size > 10_000


def test_plot_without_matplotlib_says_how_to_install(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib", None)
    path = write_result(tmp_path, "humanoid")
    assert main(["validate", str(path), "--plot", str(tmp_path / "x.png")]) == 2
    assert "pip install retarget[plot]" in capsys.readouterr().err
