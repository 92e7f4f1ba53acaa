"""Atomic writes leave either the old file or the new one, never a part, and no temp files."""

from __future__ import annotations

import pytest

from retarget.atomic import atomic_write, atomic_write_text


def test_text_lands_whole_with_its_line_ends(tmp_path):
    path = tmp_path / "sub" / "a.txt"
    atomic_write_text(path, "one\r\ntwo\n")
    assert path.read_bytes() == b"one\r\ntwo\n"
    assert [p.name for p in path.parent.iterdir()] == ["a.txt"]


def test_a_failing_writer_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    path = tmp_path / "b.bin"
    path.write_bytes(b"old")

    def broken(stream):
        stream.write(b"half")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(path, broken)
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["b.bin"]
