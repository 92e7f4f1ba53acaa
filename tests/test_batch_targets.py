"""Per-worker target cache of the batch: one compile per target, the same result as `run`."""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest

from retarget.batch import targets
from retarget.errors import ModelError
from retarget.pipeline import RunOptions
from retarget.pipeline import retarget_clip as pipeline_retarget_clip
from retarget.resources import sample_path, skeleton_path


@pytest.fixture(autouse=True)
def empty_cache():
    targets._targets.clear()
    yield
    targets._targets.clear()


def test_target_compiled_once_and_shared():
    first = targets.target_for(skeleton_path(), None, None)
    second = targets.target_for(skeleton_path(), None, None)
    assert first is second
    assert len(targets._targets) == 1


def test_edited_target_is_compiled_again(tmp_path):
    copy = tmp_path / "humanoid.xml"
    shutil.copy(skeleton_path(), copy)
    shutil.copy(skeleton_path().with_suffix(".toml"), tmp_path / "humanoid.toml")
    first = targets.target_for(copy, None, None).tree
    stat = copy.stat()
    os.utime(copy, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    again = targets.target_for(copy, None, None).tree
    assert again is not first
    assert again.nq == first.nq


def test_missing_target_is_the_usual_error(tmp_path):
    with pytest.raises(ModelError, match="no such MJCF file"):
        targets.target_for(tmp_path / "none.xml", None, None)
    assert not targets._targets


def test_same_result_as_pipeline_on_a_reused_target():
    options = RunOptions()
    loaded = targets.target_for(skeleton_path(), None, None)
    pipeline_retarget_clip(sample_path(), options, target=loaded)  # the cached target, used once already
    cached = pipeline_retarget_clip(
        sample_path(), options, target=targets.target_for(skeleton_path(), None, None)
    ).result
    plain = pipeline_retarget_clip(sample_path(), options).result
    np.testing.assert_array_equal(cached.qpos, plain.qpos)
    assert cached.info["target_prep"] == plain.info["target_prep"]
