"""`retarget inspect` through the real entry point (in-process) and the installed script."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from retarget_cli.inspect_cmd import channel_layout
from retarget_cli.main import main

from retarget.resources import sample_path, skeletons_dir

DATA = Path(__file__).resolve().parent / "data"


def inspect_json(capsys, *args: str) -> dict:
    assert main(["inspect", "--json", *args]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # one JSON object on one line
    return json.loads(out)


def test_json_on_the_bundled_cmu_walk(capsys):
    info = inspect_json(capsys, str(sample_path()))
    assert (info["frames"], info["joints"], info["end_sites"]) == (2752, 31, 7)
    assert info["fps"] == pytest.approx(120.0, rel=1e-4)  # Frame Time .0083333 -> 120.0005
    assert info["duration_s"] == pytest.approx(2752 / 120.0, rel=1e-4)
    assert (info["units"], info["up_axis"]) == ("cmu (0.056444 m)", "Y")
    # Measured 1.499 m (Head End Site to toe End Site, frame-0 T-pose; the rest pose gives
    # 25.65 units = 1.448 m). A wrong unit would give 26 m (metres), 0.26 m (cm) or 0.65 m
    # (inches) and a wrong up axis about 0.3 m, so a 5 cm band separates all of them.
    assert 1.45 <= info["height_m"] <= 1.55
    assert (
        info["channel_layout"] == "root: 6 (Xposition Yposition Zposition Zrotation Yrotation Xrotation); others: 3 ZYX"
    )
    assert "joint_map" in info and info["hierarchy"][0] == {"name": "Hips", "parent": None, "end_site": False}


def test_text_output_lists_summary_and_tree(capsys):
    assert main(["inspect", str(DATA / "tiny_2joint_crlf.bvh"), "--scale", "0.01", "--up", "y"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("frames     2 at 30 fps")
    assert out[2] == "joints     2 (+1 End Sites)"
    assert out[3] == "units      0.01 m per file unit (given)" and out[4] == "up axis    Y (given)"
    assert out[-4:] == ["hierarchy", "  Base", "    End", "      End_end  (End Site)"]


def test_scale_and_up_options_change_the_reading(capsys):
    default = inspect_json(capsys, str(DATA / "mixamo_free_lf.bvh"))
    scaled = inspect_json(capsys, str(DATA / "mixamo_free_lf.bvh"), "--scale", "0.02")
    assert (default["units"], scaled["units"]) == ("cm", "given")
    assert scaled["height_m"] == pytest.approx(2 * default["height_m"], abs=2e-4)  # 4-decimal rounding


def test_mixed_channel_layout_is_grouped():
    names = ("root", "a", "b", "c", "end")
    channels = (
        ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
        ("Zrotation", "Xrotation", "Yrotation"),
        ("Zrotation", "Xrotation", "Yrotation"),
        ("Yrotation", "Xrotation"),
        (),
    )
    assert channel_layout(names, channels, (False, False, False, False, True)) == (
        "root: 6 (Xposition Yposition Zposition Zrotation Xrotation Yrotation); others mixed: 2 x 3 ZXY, 1 x 2 YX (c)"
    )


def test_broken_file_gives_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "broken.bvh"
    path.write_text(
        "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0\n0\n"
    )
    assert main(["inspect", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == [
        f"retarget inspect: error: {path}:9: Frame Time must be a positive number of seconds, got 0"
    ]


def test_unsupported_extension_is_a_one_line_error(tmp_path, capsys):
    path = tmp_path / "clip.fbx"
    path.write_text("x")
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "'.fbx'" in err[0] and ".bvh, .mcap" in err[0]


@pytest.mark.parametrize("argv", [["--help"], ["inspect", "--help"]])
def test_help_exits_0_and_lists_defaults(argv):
    installed = Path(sys.executable).with_name("retarget")  # the console script beside python
    script = [str(installed)] if installed.is_file() else [sys.executable, "-m", "retarget_cli.main"]
    result = subprocess.run(script + argv, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    if argv == ["--help"]:
        assert "inspect" in result.stdout and "--version" in result.stdout
    else:
        for option in ("--scale S", "--up {Y,Z,auto}", "--map FILE", "--json"):
            assert option in result.stdout
        assert "(default: auto)" in result.stdout and "cmu_01_01_walk.bvh" in result.stdout


def test_json_on_an_mcap_clip_matches_its_bvh_source(capsys, shared_dir):
    mocap = shared_dir / "mocap"
    from_mcap = inspect_json(capsys, str(mocap / "mcap" / "frametransforms" / "bandai_walk_frametransforms.mcap"))
    from_bvh = inspect_json(capsys, str(mocap / "bvh" / "bandai_walk_6ch.bvh"))
    for key in ("frames", "joints", "end_sites"):
        assert from_mcap[key] == from_bvh[key]
    assert from_mcap["height_m"] == pytest.approx(from_bvh["height_m"], abs=1e-4)  # same motion, 3e-10 m FK
    assert (from_mcap["units"], from_mcap["up_axis"], from_mcap["channel_layout"]) == ("m", "Z", None)


@pytest.mark.parametrize(
    "clip, expected",
    [
        (sample_path(), "cmu"),
        (DATA / "cmu_rest_1frame.bvh", "cmu"),
        (DATA / "mixamo_free_lf.bvh", "mixamo"),
        (DATA / "biovision_2frames.bvh", "biovision"),
        (DATA / "chain_no_endsite.bvh", None),  # no humanoid names: nothing matches
    ],
)
def test_joint_map_detected_from_joint_names(capsys, clip, expected):
    assert inspect_json(capsys, str(clip))["joint_map"] == expected


def test_joint_map_given_with_map_file(capsys):
    cmu_map = skeletons_dir() / "maps" / "cmu.toml"
    assert inspect_json(capsys, str(sample_path()), "--map", str(cmu_map))["joint_map"] == "cmu"
    assert main(["inspect", str(DATA / "chain_no_endsite.bvh"), "--map", str(cmu_map)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("retarget inspect: error: ") and "child3" in err[0]


def test_role_table_with_evidence_in_json_and_text(capsys):
    info = inspect_json(capsys, str(DATA / "soma_style_apose.bvh"))
    assert info["joint_map"] == "inferred" and info["roles_error"] is None
    assert info["roles"]["left_hip"]["joint"] == "LeftLeg" and info["roles"]["left_knee"]["joint"] == "LeftShin"
    assert "thigh start" in info["roles"]["left_hip"]["evidence"] and info["roles"]["left_hip"]["sure"]
    assert info["unsure_roles"] == [] and info["role_warnings"] == []
    assert main(["inspect", str(DATA / "soma_style_apose.bvh")]) == 0
    text = capsys.readouterr().out
    assert "left_knee" in text and "LeftShin" in text and "shin start" in text


def test_non_humanoid_inspects_with_the_reason_instead_of_roles(capsys):
    info = inspect_json(capsys, str(DATA / "chain_no_endsite.bvh"))
    assert info["joint_map"] is None and info["roles"] == {}
    assert "cannot infer the roles" in info["roles_error"]
