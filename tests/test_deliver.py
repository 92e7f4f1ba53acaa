"""Run -> validate -> write of one clip (`deliver.run_validate_write`), shared by `run` and `batch`."""

from __future__ import annotations

import json

import numpy as np

from retarget.deliver import ValidateOptions, WriteOptions, run_validate_write
from retarget.errors import ModelError
from retarget.pipeline import RunOptions, load_target
from retarget.resources import skeleton_path
from retarget.result import load_npz


def test_outputs_and_document_without_validation(repo_dir, tmp_path):
    clip = repo_dir / "tests/data/mixamo_free_lf.bvh"
    out = tmp_path / "free.npz"
    done = run_validate_write(clip, RunOptions(), [out], writing=WriteOptions(mcap_encoding="json"))
    assert done.written == (out,) and done.validation is None and done.verdict is None
    np.testing.assert_array_equal(load_npz(out).qpos, done.run.result.qpos)
    document = done.to_dict()
    assert document["outputs"] == [str(out)] and "validation" not in document and "physics_output" not in document
    assert document["frames"] == load_npz(out).num_frames == 69  # the clip's 69 frames
    assert json.loads(json.dumps(document)) == document  # JSON-ready as it is


def test_a_check_that_cannot_run_is_the_verdict_error_and_the_result_is_still_written(repo_dir, tmp_path):
    missing = tmp_path / "gone.xml"  # validation reads the model from options.target: not there
    target = load_target(skeleton_path())
    out = tmp_path / "free.npz"
    done = run_validate_write(
        repo_dir / "tests/data/mixamo_free_lf.bvh",
        RunOptions(target=str(missing)),
        [out],
        ValidateOptions(validate=True),
        target=target,
    )
    assert done.verdict == "error" and isinstance(done.validation_error, ModelError)
    assert str(missing) in done.validation["error"]
    assert out.is_file() and done.to_dict()["validation"] == done.validation
