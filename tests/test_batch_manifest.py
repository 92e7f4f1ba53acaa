"""The resume manifest: hashes, round trip, and when a clip counts as up to date."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from retarget.batch.manifest import MANIFEST_NAME, Manifest, atomic_write_text, file_sha256, settings_digest
from retarget.errors import RetargetError


def test_file_sha256_known_answer(tmp_path):
    path = tmp_path / "abc"
    path.write_bytes(b"abc")
    assert file_sha256(path) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_file_sha256_of_a_file_larger_than_one_chunk(tmp_path):
    data = bytes(range(256)) * 9000  # 2.2 MiB: several read chunks
    (tmp_path / "big").write_bytes(data)
    assert file_sha256(tmp_path / "big") == hashlib.sha256(data).hexdigest()


def test_settings_digest_ignores_key_order_and_sees_any_change():
    a = {"run": {"reroot": True, "sweeps": 12}, "formats": ["npz"]}
    b = {"formats": ["npz"], "run": {"sweeps": 12, "reroot": True}}
    assert settings_digest(a) == settings_digest(b)
    assert settings_digest(a) != settings_digest({**a, "run": {"reroot": True, "sweeps": 13}})


@pytest.fixture
def manifest(tmp_path: Path) -> Manifest:
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / "sub" / "walk.npz").write_bytes(b"result")
    m = Manifest(out)
    m.record(
        "sub/walk",
        "/in/walk.bvh",
        "in-sha",
        "set-sha",
        {"sub/walk.npz": file_sha256(out / "sub" / "walk.npz")},
        {"clip": "sub/walk", "status": "ok", "frames": 3},
    )
    m.save()
    return Manifest.load(out)


def test_round_trip_and_current_record(manifest):
    assert manifest.current_record("sub/walk", "in-sha", "set-sha") == {"clip": "sub/walk", "status": "ok", "frames": 3}


@pytest.mark.parametrize(
    "name, input_sha, settings_sha",
    [("other", "in-sha", "set-sha"), ("sub/walk", "changed", "set-sha"), ("sub/walk", "in-sha", "changed")],
)
def test_changed_input_or_settings_is_not_current(manifest, name, input_sha, settings_sha):
    assert manifest.current_record(name, input_sha, settings_sha) is None


def test_deleted_or_modified_output_is_not_current(manifest):
    output = manifest.out_dir / "sub" / "walk.npz"
    output.write_bytes(b"other bytes")
    assert manifest.current_record("sub/walk", "in-sha", "set-sha") is None
    output.unlink()
    assert manifest.current_record("sub/walk", "in-sha", "set-sha") is None


def test_forget_and_missing_manifest(tmp_path, manifest):
    manifest.forget("sub/walk")
    assert manifest.current_record("sub/walk", "in-sha", "set-sha") is None
    assert Manifest.load(tmp_path / "nowhere").entries == {}


def test_corrupt_manifest_is_a_clear_error(tmp_path):
    (tmp_path / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(RetargetError, match="unreadable manifest"):
        Manifest.load(tmp_path)


def test_manifest_of_another_version_is_ignored(tmp_path):
    (tmp_path / MANIFEST_NAME).write_text(json.dumps({"manifest_version": 99, "clips": {"x": {}}}))
    assert Manifest.load(tmp_path).entries == {}


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    atomic_write_text(tmp_path / "deep" / "a.json", "{}\n")
    assert [p.name for p in (tmp_path / "deep").iterdir()] == ["a.json"]
    assert (tmp_path / "deep" / "a.json").read_text() == "{}\n"
