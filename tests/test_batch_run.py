"""`run_batch` in this process (workers=0): statuses, outputs, resume, validation, errors."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from batch_clips import DATA, broken_bvh, copy, npz_qpos, small_library

from retarget import deliver as deliver_module
from retarget.batch import BatchOptions, run_batch
from retarget.errors import RetargetError
from retarget.pipeline import RunOptions
from retarget.result import load_npz


@pytest.fixture
def calls(monkeypatch) -> list[str]:
    """Counts pipeline calls (clips actually retargeted) in this process."""
    seen: list[str] = []
    real = deliver_module.retarget_clip

    def counting(path, options, **kw):
        seen.append(Path(path).name)
        return real(path, options, **kw)

    monkeypatch.setattr(deliver_module, "retarget_clip", counting)
    return seen


def by_clip(report) -> dict[str, dict]:
    return {r["clip"]: r for r in report.records}


def test_library_statuses_outputs_and_summary(tmp_path):
    lib = small_library(tmp_path / "lib")
    broken_bvh(lib / "broken.bvh")
    copy("mixamo_free_frametransforms.mcap", lib / "mixamo" / "free_tf.mcap")
    out = tmp_path / "out"
    report = run_batch([lib], BatchOptions(out_dir=out, formats=("npz", "bvh"), workers=0))
    records = by_clip(report)
    assert set(records) == {"mixamo/free", "mixamo/free_tf", "cmu_rest", "chain", "broken"}
    assert {k: r["status"] for k, r in records.items()} == {
        "mixamo/free": "ok",
        "mixamo/free_tf": "ok",
        "cmu_rest": "ok",
        "chain": "error",
        "broken": "error",
    }
    assert report.exit_code == 2
    assert "cannot infer the roles" in records["chain"]["message"]
    assert records["broken"]["message"].startswith(str(lib / "broken.bvh"))
    assert all("\n" not in r["message"] for r in records.values())

    walk = records["mixamo/free"]
    assert walk["frames"] == 69 and walk["frames_per_s"] > 0
    assert walk["skate_left_source_cm_s"] >= 0 and walk["error_left_foot_median_mm"] >= 0
    result = load_npz(out / "mixamo" / "free.npz")
    assert result.num_frames == 69 and (out / "mixamo" / "free.bvh").is_file()
    assert not (out / "chain.npz").exists() and not list(out.glob(".retarget-partial*"))
    assert not list(out.rglob("*.tmp"))

    rows = json.loads((out / "summary.json").read_text())["clips"]
    assert [r["clip"] for r in rows] == [r["clip"] for r in report.records]
    assert len((out / "summary.csv").read_text().splitlines()) == 1 + 5


def test_second_run_skips_without_calling_the_pipeline(tmp_path, calls):
    lib = small_library(tmp_path / "lib")
    options = BatchOptions(out_dir=tmp_path / "out", workers=0)
    first = by_clip(run_batch([lib], options))
    assert sorted(calls) == ["chain.bvh", "cmu_rest.bvh", "free.bvh"]
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())

    calls.clear()
    second = by_clip(run_batch([lib], options))
    assert calls == ["chain.bvh"]  # the unreadable clip has no outputs: it is tried again
    assert second["mixamo/free"]["status"] == "skipped" and second["mixamo/free"]["previous_status"] == "ok"
    assert second["mixamo/free"]["frames"] == first["mixamo/free"]["frames"] == 69
    assert second["mixamo/free"]["time_s"] == first["mixamo/free"]["time_s"]  # the previous record
    assert json.loads((tmp_path / "out" / "manifest.json").read_text()) == manifest

    calls.clear()
    run_batch([lib], replace(options, force=True))
    assert sorted(calls) == ["chain.bvh", "cmu_rest.bvh", "free.bvh"]


def test_changed_option_input_or_missing_output_redoes_the_clip(tmp_path, calls):
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "rest.bvh")
    copy("biovision_2frames.bvh", lib / "bio.bvh")
    options = BatchOptions(out_dir=tmp_path / "out", workers=0)
    run_batch([lib], options)

    calls.clear()
    run_batch([lib], replace(options, run=RunOptions(reroot=False)))
    assert sorted(calls) == ["bio.bvh", "rest.bvh"]

    calls.clear()
    run_batch([lib], replace(options, formats=("npz", "bvh")))
    assert sorted(calls) == ["bio.bvh", "rest.bvh"]

    run_batch([lib], options)
    calls.clear()
    with open(lib / "bio.bvh", "a") as stream:  # the input's bytes change
        stream.write("\n")
    report = run_batch([lib], options)
    assert calls == ["bio.bvh"] and by_clip(report)["rest"]["status"] == "skipped"

    calls.clear()
    (tmp_path / "out" / "rest.npz").unlink()
    run_batch([lib], options)
    assert calls == ["rest.bvh"] and (tmp_path / "out" / "rest.npz").is_file()


def test_real_validation_sets_verdict_and_status(tmp_path):
    copy("biovision_2frames.bvh", tmp_path / "lib" / "bio.bvh")
    report = run_batch([tmp_path / "lib"], BatchOptions(out_dir=tmp_path / "out", validate=True, workers=0))
    record = report.records[0]
    assert record["validation"] in ("pass", "fail")
    assert record["status"] == ("ok" if record["validation"] == "pass" else "failed_validation")
    assert report.exit_code == (0 if record["validation"] == "pass" else 1)
    assert (tmp_path / "out" / "bio.npz").is_file()  # written whatever the verdict


def test_validation_exit_codes_two_wins_over_one(tmp_path, monkeypatch):
    # Verdicts fixed here: the real ones follow the solver, which is still being tuned.
    def verdict_by_clip(result, options, checks):
        failing = Path(result.source_path).name == "bio.bvh"
        return ({"verdict": "fail" if failing else "pass", "failed": ["rollout"] if failing else []}, None, None)

    monkeypatch.setattr(deliver_module, "validate_run", verdict_by_clip)
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "rest.bvh")
    copy("biovision_2frames.bvh", lib / "bio.bvh")
    options = BatchOptions(out_dir=tmp_path / "out", validate=True, workers=0)
    records = by_clip(report := run_batch([lib], options))
    assert records["rest"]["status"] == "ok" and records["rest"]["validation"] == "pass"
    assert records["bio"]["status"] == "failed_validation"
    assert records["bio"]["message"] == "validation failed: rollout"
    assert (tmp_path / "out" / "bio.npz").is_file()  # a result that fails validation is still written
    assert report.exit_code == 1

    again = run_batch([lib], options)
    assert by_clip(again)["bio"]["status"] == "skipped" and again.exit_code == 1  # its previous verdict

    copy("chain_no_endsite.bvh", lib / "chain.bvh")
    assert run_batch([lib], options).exit_code == 2


def test_unexpected_exception_is_reported_and_the_batch_goes_on(tmp_path, monkeypatch):
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "rest.bvh")
    copy("biovision_2frames.bvh", lib / "bio.bvh")
    real = deliver_module.retarget_clip

    def flaky(path, options, **kw):
        if Path(path).name == "bio.bvh":
            raise ZeroDivisionError("division by zero\nsecond line")
        return real(path, options, **kw)

    monkeypatch.setattr(deliver_module, "retarget_clip", flaky)
    report = run_batch([lib], BatchOptions(out_dir=tmp_path / "out", workers=0))
    records = by_clip(report)
    assert records["bio"] == {
        **records["bio"],
        "status": "error",
        "message": "ZeroDivisionError: division by zero second line",
    }
    assert records["rest"]["status"] == "ok" and report.exit_code == 2


def test_mcap_outputs_and_bad_options(tmp_path):
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "rest.bvh")
    report = run_batch(
        [lib / "rest.bvh"], BatchOptions(out_dir=tmp_path / "out", formats=("mcap",), mcap_encoding="json", workers=0)
    )
    assert report.records[0]["outputs"].keys() == {"rest.mcap"} and (tmp_path / "out" / "rest.mcap").is_file()
    with pytest.raises(RetargetError, match="unknown output format 'fbx'"):
        BatchOptions(out_dir=tmp_path, formats=("fbx",))
    with pytest.raises(RetargetError, match="workers must be >= 0"):
        BatchOptions(out_dir=tmp_path, workers=-1)
    with pytest.raises(RetargetError, match="target model not found"):
        run_batch([lib], BatchOptions(out_dir=tmp_path / "o2", run=RunOptions(target=str(tmp_path / "no.xml"))))


def test_same_results_as_a_single_run(tmp_path):
    from retarget.pipeline import retarget_clip

    copy("mixamo_free_lf.bvh", tmp_path / "lib" / "free.bvh")
    run_batch([tmp_path / "lib"], BatchOptions(out_dir=tmp_path / "out", workers=0))
    single = retarget_clip(DATA / "mixamo_free_lf.bvh")
    np.testing.assert_allclose(npz_qpos(tmp_path / "out" / "free.npz"), single.result.qpos, rtol=0, atol=1e-12)


def test_outputs_are_listed_in_the_manifest_before_they_appear(tmp_path, monkeypatch):
    from retarget.batch import run as run_module

    real = run_module.publish
    seen = []

    def checking(job):
        listed = json.loads((Path(job.out_dir) / "manifest.json").read_text())["clips"][job.name]["outputs"]
        assert sorted(listed) == ["rest.bvh", "rest.npz"]
        assert not any(Path(p).exists() for p in job.outputs)  # written by the worker into staging only
        assert sorted(p.name for p in Path(job.staging).iterdir()) == ["rest.bvh", "rest.npz"]
        seen.append(job.name)
        real(job)

    monkeypatch.setattr(run_module, "publish", checking)
    copy("cmu_rest_1frame.bvh", tmp_path / "lib" / "rest.bvh")
    out = tmp_path / "out"
    report = run_batch([tmp_path / "lib"], BatchOptions(out_dir=out, formats=("npz", "bvh"), workers=0))
    assert seen == ["rest"] and report.records[0]["status"] == "ok"
    assert (out / "rest.npz").is_file() and (out / "rest.bvh").is_file()


def test_output_that_cannot_be_moved_into_place_is_an_error_and_unlisted(tmp_path):
    lib = tmp_path / "lib"
    copy("cmu_rest_1frame.bvh", lib / "sub" / "rest.bvh")
    copy("biovision_2frames.bvh", lib / "bio.bvh")
    out = tmp_path / "out"
    out.mkdir()
    (out / "sub").write_text("a plain file where the output folder should be")
    report = run_batch([lib], BatchOptions(out_dir=out, workers=0))
    records = by_clip(report)
    assert records["sub/rest"]["status"] == "error" and report.exit_code == 2
    assert records["sub/rest"]["message"].startswith("could not move the outputs into place: ")
    assert records["bio"]["status"] == "ok"
    assert sorted(json.loads((out / "manifest.json").read_text())["clips"]) == ["bio"]
    assert not list(out.glob(".retarget-partial*"))


def test_physics_output_beside_each_result_resumable(tmp_path, calls):
    from batch_clips import CMU_SAMPLE, cut_bvh

    lib = tmp_path / "lib"
    cut_bvh(CMU_SAMPLE, lib / "walk.bvh", 60)  # 0.5 s of the bundled sample
    options = BatchOptions(out_dir=tmp_path / "out", workers=0, physics_output=True)
    report = run_batch([lib], options)
    record = by_clip(report)["walk"]
    out = tmp_path / "out"
    assert record["status"] == "ok" and set(record["outputs"]) == {"walk.npz", "walk.physics.npz"}
    result, sim = load_npz(out / "walk.npz"), load_npz(out / "walk.physics.npz")
    assert record["validation"] in ("pass", "fail")  # the rollout's verdict, reported not enforced
    assert sim.info["physics"]["input_frames"] == result.num_frames >= sim.num_frames
    # the rollout starts from the result's first frame, and body poses are the simulated qpos's
    assert np.array_equal(sim.qpos[0], result.qpos[0])
    assert np.allclose(sim.body_pos[:, 1], sim.qpos[:, :3], atol=1e-12)  # the root body is the free joint
    manifest = json.loads((out / "manifest.json").read_text())["clips"]["walk"]["outputs"]
    assert set(manifest) == {"walk.npz", "walk.physics.npz"}

    calls.clear()
    assert by_clip(run_batch([lib], options))["walk"]["status"] == "skipped" and calls == []
    (out / "walk.physics.npz").unlink()  # a missing physics output redoes its clip
    run_batch([lib], options)
    assert calls == ["walk.bvh"] and (out / "walk.physics.npz").is_file()
    calls.clear()
    run_batch([lib], replace(options, physics_output=False))  # other settings: redone
    assert calls == ["walk.bvh"]
