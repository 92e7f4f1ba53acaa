"""`retarget run` and `retarget cleanup` from the command line: outputs, JSON, bad input."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from retarget_cli.main import main

from retarget.io.bvh import load_bvh
from retarget.io.mcap import load_mcap
from retarget.result import load_npz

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


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["-o", "out.txt"], "unknown output format '.txt'; valid: .npz, .bvh, .mcap"),
        (["--priorities", "hands,feet"], "unknown priority group"),
        (["--target", "missing.xml"], "no such MJCF file"),
    ],
)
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


# --- progress on a terminal, silence elsewhere -------------------------------------------------


class FakeTerminal:
    """stderr that says it is a terminal and keeps what was written."""

    def __init__(self):
        import io

        self.buffer = io.StringIO()

    def write(self, text):
        return self.buffer.write(text)

    def flush(self):
        pass

    def isatty(self):
        return True


@pytest.fixture(scope="module")
def long_clip(tmp_path_factory):
    """The bundled sample's first 700 frames: longer than one progress chunk (500 frames)."""
    from test_fuzz_inputs import cut_bvh

    from retarget.resources import sample_path

    path = tmp_path_factory.mktemp("long") / "walk700.bvh"
    path.write_text(cut_bvh(sample_path().read_text(), 700))
    return path


def _progress_lines(text: str) -> list[str]:
    return [part.strip() for part in text.split("\r") if part.strip()]


def test_run_shows_frames_and_time_left_on_a_terminal(monkeypatch, capsys, tmp_path, long_clip):
    import retarget.warmup

    monkeypatch.setattr(retarget.warmup, "kernels_cached", lambda: True)
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main(["run", str(long_clip), "-o", str(tmp_path / "o.npz"), "--validate", "--no-reroot"]) in (0, 1)
    lines = _progress_lines(terminal.buffer.getvalue())
    frames = 699  # the leading T-pose frame is dropped
    assert lines[0] == f"retarget run: solving: 0/{frames} frames (0%)"
    assert re.fullmatch(
        rf"retarget run: solving: {frames}/{frames} frames \(100%\), \d+ frames/s, 0:00 left",
        lines[lines.index(next(x for x in lines if f"{frames}/{frames}" in x))],
    )
    assert any(x.startswith(f"retarget run: validating: dynamics: {frames}/{frames} frames (100%)") for x in lines)
    assert terminal.buffer.getvalue().endswith("\r")  # the line is erased before the summary
    assert "solved in" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["run", "cleanup"])
def test_no_progress_into_a_pipe_or_with_json(monkeypatch, capsys, tmp_path, long_clip, command):
    import retarget.warmup

    monkeypatch.setattr(retarget.warmup, "kernels_cached", lambda: True)
    out = tmp_path / "o.bvh"
    assert main([command, str(long_clip), "-o", str(out)]) == 0  # capsys: stderr is not a terminal
    assert capsys.readouterr().err == ""
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main([command, str(long_clip), "-o", str(out), "--json"]) == 0
    assert terminal.buffer.getvalue() == ""
    capsys.readouterr()


def test_cleanup_shows_progress_on_a_terminal(monkeypatch, capsys, tmp_path, long_clip):
    import retarget.warmup

    monkeypatch.setattr(retarget.warmup, "kernels_cached", lambda: True)
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main(["cleanup", str(long_clip), "-o", str(tmp_path / "c.bvh")]) == 0
    lines = _progress_lines(terminal.buffer.getvalue())
    assert lines[0].startswith("retarget cleanup: solving: 0/") and "(100%)" in lines[-1]
    capsys.readouterr()
