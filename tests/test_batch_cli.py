"""`retarget batch` on the command line: options, JSON output, exit codes, errors."""

from __future__ import annotations

import json

import pytest
from batch_clips import broken_bvh, copy
from retarget_cli.main import main


def test_json_summary_and_exit_code_two_for_an_unreadable_clip(tmp_path, capsys):
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "a" / "rest.bvh")
    broken_bvh(lib / "broken.bvh")
    code = main(
        [
            "batch",
            str(lib),
            "-o",
            str(tmp_path / "out"),
            "--workers",
            "0",
            "--format",
            "npz,bvh",
            "--no-reroot",
            "--sweeps",
            "6",
            "--json",
        ]
    )
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert code == 2 and summary["exit_code"] == 2
    statuses = {r["clip"]: r["status"] for r in summary["clips"]}
    assert statuses == {"a/rest": "ok", "broken": "error"}
    assert (tmp_path / "out" / "a" / "rest.bvh").is_file() and (tmp_path / "out" / "a" / "rest.npz").is_file()
    assert "[2/2]" in captured.err  # plain progress lines: stderr is not a terminal here
    options = json.loads((tmp_path / "out" / "manifest.json").read_text())["clips"]["a/rest"]
    assert options["record"]["status"] == "ok"


def test_table_output_and_resume(tmp_path, capsys):
    copy("cmu_rest_1frame.bvh", tmp_path / "rest.bvh")
    args = ["batch", str(tmp_path / "rest.bvh"), "-o", str(tmp_path / "out"), "--workers", "0"]
    assert main(args) == 0
    assert "1 clips: 1 ok" in capsys.readouterr().out
    assert main(args) == 0
    assert "skipped (ok)" in capsys.readouterr().out
    assert main([*args, "--force"]) == 0
    assert "1 clips: 1 ok" in capsys.readouterr().out


def test_missing_input_is_one_line_and_exit_two(tmp_path, capsys):
    assert main(["batch", str(tmp_path / "nothing"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0 and "no such file or folder" in err


def test_bad_format_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["batch", str(tmp_path), "-o", str(tmp_path / "out"), "--format", "npz,fbx"])
    assert exit_info.value.code == 2 and "unknown output format 'fbx'" in capsys.readouterr().err


def test_help_lists_the_batch_options(capsys):
    with pytest.raises(SystemExit):
        main(["batch", "--help"])
    text = capsys.readouterr().out
    for option in (
        "--workers",
        "--force",
        "--scheduler",
        "--format",
        "--validate",
        "--target",
        "--json",
        "--physics-output",
        "--assist",
    ):
        assert option in text


def test_physics_output_option_writes_the_simulated_motion(tmp_path, capsys):
    copy("cmu_rest_1frame.bvh", tmp_path / "rest.bvh")
    out = tmp_path / "out"
    assert main(["batch", str(tmp_path / "rest.bvh"), "-o", str(out), "--workers", "0", "--physics-output"]) == 0
    assert (out / "rest.npz").is_file() and (out / "rest.physics.npz").is_file()
    capsys.readouterr()
