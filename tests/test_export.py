"""retarget.export: outputs by extension, all or nothing."""

from __future__ import annotations

import errno
import os

import pytest
from test_fuzz_inputs import cut_bvh

import retarget.io.mcap as mcap_module
from retarget.errors import OutputPathError, OutputWriteError
from retarget.export import check_output_paths, write_outputs
from retarget.pipeline import retarget_clip
from retarget.resources import sample_path


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    clip = tmp_path_factory.mktemp("export") / "clip.bvh"
    clip.write_text(cut_bvh(sample_path().read_text(), 12))
    return retarget_clip(clip)


def test_a_failing_output_removes_the_ones_written_before_it(monkeypatch, tmp_path, run):
    def disk_full(path, result, **options):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(mcap_module, "write_result_mcap", disk_full)
    outputs = [tmp_path / "a.npz", tmp_path / "b.bvh", tmp_path / "c.mcap"]
    with pytest.raises(OutputWriteError) as info:
        write_outputs(run.result, run.tree, outputs)
    assert str(info.value) == f"{outputs[2]}: cannot write: No space left on device; nothing was written"
    assert list(tmp_path.iterdir()) == []


def test_every_format_is_written(tmp_path, run):
    outputs = [tmp_path / "a.npz", tmp_path / "b.bvh", tmp_path / "c.mcap"]
    assert write_outputs(run.result, run.tree, outputs) == outputs
    assert all(p.stat().st_size > 0 for p in outputs)


def test_output_paths_are_checked_folder_first_then_extension(tmp_path):
    with pytest.raises(OutputPathError, match="is an existing folder"):
        check_output_paths([tmp_path])  # no suffix, but the message says what is wrong
    with pytest.raises(OutputPathError, match=r"unknown output format '.txt'; valid: .npz, .bvh, .mcap"):
        check_output_paths([tmp_path / "a.txt"])
    with pytest.raises(OutputPathError, match="is the input"):
        check_output_paths([tmp_path / "clip.npz"], [tmp_path / "clip.npz"])
