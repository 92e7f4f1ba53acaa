"""`retarget map`: a clip's complete inferred map as TOML that reads back to the same table."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from cli.main import main
from retarget.io import load_clip
from retarget.jointmap import builtin_conventions, load_convention, resolve_source_map

DATA = Path(__file__).resolve().parent / "data"


def test_written_map_reads_back_to_the_inferred_table(tmp_path, capsys):
    out = tmp_path / "my_map.toml"
    assert main(["map", str(DATA / "soma_style_apose.bvh"), "-o", str(out)]) == 0
    data = tomllib.loads(out.read_text())
    motion = load_clip(DATA / "soma_style_apose.bvh").motion
    inferred = resolve_source_map(motion)
    assert data["name"] == "my_map" and data["roles"] == dict(inferred.roles)
    assert data["target"]["left_knee"] == "left_shin"  # the bundled humanoid's sidecar
    assert data["target"]["effectors"]["head"] == "head_top"
    assert data["target"]["solver"]["joints"]["left_knee"]["reach_deg"] == [5, 150]
    # passing it back changes nothing, and names the file
    again = resolve_source_map(motion, out)
    assert dict(again.roles) == dict(inferred.roles) and again.path == str(out)
    text = out.read_text()
    assert "# spine" not in text and "other joints of the chain" in text
    schema = next(line for line in text.splitlines() if "Schema: " in line).split("Schema: ")[1]
    assert Path(schema).is_file()


def test_missing_roles_are_commented_lines_to_fill(tmp_path, shared_dir):
    out = tmp_path / "sst.toml"
    clip = shared_dir / "mocap" / "bvh" / "root_above_pelvis_walkcircle_sst.bvh"
    assert main(["map", str(clip), "-o", str(out)]) == 0
    text = out.read_text()
    assert "# spine: not inferred" in text and "# neck = " in text
    assert "spine" not in load_convention(out).roles


def test_bundled_maps_print_to_stdout(capsys):
    for convention in builtin_conventions():
        assert main(["map", "--bundled", convention.name]) == 0
        assert capsys.readouterr().out == Path(convention.path).read_text()
    assert main(["map", "--bundled", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bundled maps: bandai, biovision, cmu, lafan, mixamo" in err[0]


@pytest.mark.parametrize(
    "output, fragment",
    [
        ("", "is a folder"),
        ("map.txt", "a map is a .toml file"),
    ],
)
def test_bad_output_is_refused_before_any_work(tmp_path, capsys, output, fragment):
    target = tmp_path / output if output else tmp_path
    assert main(["map", str(DATA / "soma_style_apose.bvh"), "-o", str(target)]) == 2
    assert fragment in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_non_humanoid_still_gets_a_map_to_fill(tmp_path, capsys):
    out = tmp_path / "chain.toml"
    assert main(["map", str(DATA / "chain_no_endsite.bvh"), "-o", str(out)]) == 0
    assert "cannot infer the roles" in capsys.readouterr().err
    assert '# pelvis = "JOINT_NAME"' in out.read_text()
