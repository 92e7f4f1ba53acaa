"""`--physics-output`: the rollout's simulated motion written as a result file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from retarget_cli.main import main
from validation_cases import FPS, MODELS, load, make_result, planted, standing, write_result

from retarget.result import Support, load_npz, save_npz


def test_standing_result_comes_back_as_the_same_motion_on_the_floor(tmp_path):
    path = write_result(tmp_path, "humanoid")
    out = tmp_path / "sim" / "physics.npz"
    assert main(["validate", str(path), "--physics-output", str(out)]) == 0
    sim, ref = load_npz(out), load_npz(path)
    assert sim.num_frames == ref.num_frames and sim.fps == ref.fps
    assert sim.joint_names == ref.joint_names and sim.body_names == ref.body_names
    # standing still is tracked to well under a centimetre and a hundredth of a radian
    assert np.abs(sim.qpos[:, :3] - ref.qpos[:, :3]).max() < 0.01  # m
    assert np.abs(sim.qpos[:, 7:] - ref.qpos[:, 7:]).max() < 0.01  # rad
    assert sim.contacts.all() and np.all(sim.support == int(Support.BOTH))
    # body poses are the forward kinematics of the simulated qpos: the root body is qpos[:3]
    assert np.allclose(sim.body_pos[:, 1], sim.qpos[:, :3], atol=1e-12)
    assert sim.info["physics"]["frames"] == ref.num_frames and not sim.info["physics"]["fell"]
    assert not list(out.parent.glob(".*"))  # written atomically


def test_unsupported_motion_is_cut_at_the_fall(tmp_path):
    model = load("humanoid")
    qpos = standing(model, 120)
    qpos[:, 2] += np.clip(np.arange(120) / FPS - 0.2, 0.0, None) * 2.0  # flies up at 2 m/s
    path = tmp_path / "fly.npz"
    save_npz(path, make_result(model, MODELS["humanoid"], qpos, planted(120)))
    out = tmp_path / "physics.npz"
    assert main(["validate", str(path), "--physics-output", str(out)]) == 1
    sim = load_npz(out)
    fall = sim.info["physics"]["fall_frame"]
    assert sim.info["physics"]["fell"] and sim.num_frames == fall + 1 < 120
    # the simulated body can push itself up but not fly: rising onto its toes lifts the ankles by
    # at most the toe's reach ahead of them (0.195 m on the bundled humanoid)
    assert sim.qpos[:, 2].max() < qpos[0, 2] + 0.195  # m
    assert sim.qpos[fall, 2] < qpos[fall, 2] - 0.1  # m: far below the flying reference


@pytest.mark.parametrize(
    "args, words",
    [
        (["--physics-output", "out.bvh"], "expected a .npz"),
        (["--physics-output", "out.npz", "--no-rollout"], "drop --no-rollout"),
    ],
)
def test_bad_physics_output_options_are_one_line_exit_2(tmp_path, capsys, monkeypatch, args, words):
    path = write_result(tmp_path, "humanoid")
    monkeypatch.chdir(tmp_path)
    assert main(["validate", str(path), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out.npz").exists()


def test_run_writes_the_physics_output_next_to_the_result(repo_dir, tmp_path, capsys):
    clip = repo_dir / "tests" / "data" / "mixamo_free_lf.bvh"
    out, physics = tmp_path / "clip.npz", tmp_path / "clip_physics.npz"
    code = main(["run", str(clip), "-o", str(out), "--physics-output", str(physics), "--json"])
    assert code == 0  # without --validate the verdict does not set the exit code
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["physics_output"] == str(physics) and "validation" in summary
    sim, ref = load_npz(physics), load_npz(out)
    assert sim.body_names == ref.body_names and sim.num_frames <= ref.num_frames
    assert sim.info["physics"]["input_frames"] == ref.num_frames
