"""Clip discovery: folders (recursive), files, globs; names that mirror the input tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from retarget.batch.discover import Clip, discover_clips, unique_names
from retarget.errors import RetargetError


def touch(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("x")
    return path


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    root = tmp_path / "lib"
    for rel in ("a/walk.bvh", "a/deep/run.BVH", "b/jump.mcap", "top.bvh", "notes.txt", "b/readme.md"):
        touch(root / rel)
    return root


def names(clips: list[Clip]) -> list[str]:
    return [c.name for c in clips]


def test_folder_is_searched_recursively_and_mirrors_the_tree(tree):
    clips = discover_clips([tree])
    assert names(clips) == ["a/deep/run", "a/walk", "b/jump", "top"]
    assert all(c.source.is_absolute() and c.source.is_file() for c in clips)


def test_file_given_directly_is_named_by_its_stem(tree):
    assert names(discover_clips([tree / "a" / "deep" / "run.BVH"])) == ["run"]


def test_glob_names_are_relative_to_the_patterns_fixed_folder(tree):
    assert names(discover_clips([str(tree / "**" / "*.bvh")])) == ["a/walk", "top"]
    assert names(discover_clips([str(tree / "b" / "*")])) == ["jump"]


def test_output_path_keeps_sub_folders(tree, tmp_path):
    clip = discover_clips([tree])[0]
    assert clip.output(tmp_path / "out", "npz") == tmp_path / "out" / "a" / "deep" / "run.npz"


def test_same_clip_twice_counts_once(tree):
    clips = discover_clips([tree, tree / "top.bvh", str(tree / "*.bvh")])
    assert names(clips) == ["a/deep/run", "a/walk", "b/jump", "top"]


def test_name_collisions_are_resolved_by_source_order_not_input_order(tmp_path):
    first, second = touch(tmp_path / "x" / "walk.bvh"), touch(tmp_path / "y" / "walk.bvh")
    for order in ([first, second], [second, first]):
        clips = {c.source: c.name for c in discover_clips(order)}
        assert clips == {first.resolve(): "walk", second.resolve(): "walk-2"}


def test_collision_suffix_skips_names_already_taken(tmp_path):
    pairs = [(Path("/a/walk.bvh"), "walk"), (Path("/a/walk-2.bvh"), "walk-2"), (Path("/b/walk.bvh"), "walk")]
    assert names(unique_names(pairs)) == ["walk", "walk-2", "walk-3"]


def test_same_stem_in_two_formats_gets_distinct_names(tmp_path):
    touch(tmp_path / "lib" / "walk.bvh")
    touch(tmp_path / "lib" / "walk.mcap")
    assert names(discover_clips([tmp_path / "lib"])) == ["walk", "walk-2"]


def test_output_folder_inside_an_input_folder_is_left_out(tree):
    touch(tree / "out" / "a" / "walk.bvh")  # a previous run's BVH output
    assert "out/a/walk" not in names(discover_clips([tree], exclude=tree / "out"))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda root: root / "missing.bvh", "no such file or folder"),
        (lambda root: root / "notes.txt", "not a clip"),
        (lambda root: str(root / "*.fbx"), "matches no"),
        (lambda root: touch(root / "empty" / "x.txt").parent, "no .bvh or .mcap clip found"),
    ],
)
def test_bad_inputs_raise_a_clear_error(tree, make, match):
    with pytest.raises(RetargetError, match=match):
        discover_clips([make(tree)])


@pytest.mark.parametrize("name", ["", "../escape", "/abs/path"])
def test_clip_name_must_stay_inside_the_output_folder(name):
    with pytest.raises(RetargetError, match="relative path"):
        Clip(Path("/x.bvh"), name)
