"""`retarget run` and `retarget cleanup` from the command line: outputs, JSON, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retarget.io.bvh import load_bvh
from retarget.io.mcap import load_mcap
from retarget.result import load_npz
from retarget_cli.main import main

MIXAMO = "tests/data/mixamo_free_lf.bvh"


def test_run_writes_every_format_and_a_json_summary(repo_dir, tmp_path, capsys):
    outs = [tmp_path / "out.npz", tmp_path / "out.bvh", tmp_path / "out.mcap"]
    code = main(["run", str(repo_dir / MIXAMO), "--json"] + sum((["-o", str(p)] for p in outs), []))
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 69 and summary["outputs"] == [str(p) for p in outs]
    result = load_npz(outs[0])
    assert result.qpos.shape[0] == 69 and result.joint_map == "mixamo"
    bvh = load_bvh(outs[1])
    assert bvh.skeleton.names[0] == "pelvis" and bvh.motion.num_frames == 69
    # The BVH of the target skeleton reproduces its body positions (cm, Y-up round trip).
    from retarget.kinematics import forward_kinematics
    world, _ = forward_kinematics(bvh.motion)
    bodies = [result.body_names.index(n) for n in bvh.skeleton.names]
    np.testing.assert_allclose(world, result.body_pos[:, bodies], atol=1e-6)
    clip = load_mcap(outs[2])
    assert clip.motion.num_frames == 69
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp files left


def test_run_without_output_writes_next_to_the_current_folder(repo_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(repo_dir / MIXAMO)]) == 0
    text = capsys.readouterr().out
    assert (tmp_path / "mixamo_free_lf_humanoid.npz").is_file()
    assert "wrote mixamo_free_lf_humanoid.npz" in text and "effector error" in text


@pytest.mark.parametrize("args, fragment", [
    (["-o", "out.txt"], "unknown output format '.txt'; valid: .npz, .bvh, .mcap"),
    (["--priorities", "hands,feet"], "unknown priority group"),
    (["--target", "missing.xml"], "no such MJCF file"),
])
def test_bad_run_input_is_one_line_and_exit_2(repo_dir, tmp_path, monkeypatch, capsys, args, fragment):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(repo_dir / MIXAMO)] + args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and "Traceback" not in err[0]
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_cleanup_cli_rejects_a_non_bvh_output(repo_dir, tmp_path, capsys):
    assert main(["cleanup", str(repo_dir / MIXAMO), "-o", str(tmp_path / "x.npz")]) == 2
    assert "expected a .bvh output" in capsys.readouterr().err


def test_cleanup_cli_prints_skate_before_and_after(repo_dir, tmp_path, capsys):
    out = tmp_path / "clean.bvh"
    assert main(["cleanup", str(repo_dir / MIXAMO), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "left foot skate during contact" in text and out.is_file()
    assert load_bvh(out).channels == load_bvh(repo_dir / MIXAMO).channels
