"""The solver is compiled once in the batch process, before any clip runs, when the cache is cold."""

from __future__ import annotations

import io

import pytest
from batch_clips import copy

from retarget import deliver as deliver_module
from retarget.batch import BatchOptions, LineProgress, run_batch, warmup
from retarget.ik import kernels_cached


@pytest.fixture
def events(monkeypatch) -> list[str]:
    """Order of compiling and clips run (in this process, workers=0)."""
    seen: list[str] = []
    real = deliver_module.retarget_clip
    monkeypatch.setattr(warmup, "compile_solver", lambda: seen.append("compile"))

    def counting(path, options, **kw):
        seen.append("clip")
        return real(path, options, **kw)

    monkeypatch.setattr(deliver_module, "retarget_clip", counting)
    return seen


def test_cold_cache_compiles_first_and_says_so(tmp_path, monkeypatch, events):
    monkeypatch.setattr(warmup, "kernels_cached", lambda: False)
    copy("cmu_rest_1frame.bvh", tmp_path / "lib" / "rest.bvh")
    stream = io.StringIO()
    options = BatchOptions(out_dir=tmp_path / "out", workers=0)
    run_batch([tmp_path / "lib"], options, progress=LineProgress(stream))
    assert events == ["compile", "clip"]
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("retarget batch: compiling the solver") and "first run only" in lines[0]
    assert lines[1].startswith("retarget batch: solver compiled in ")
    assert lines[2].startswith("[1/1] rest: ok")

    events.clear()
    run_batch([tmp_path / "lib"], options, progress=LineProgress(stream))  # nothing to do: nothing compiled
    assert events == []


def test_warm_cache_compiles_nothing(tmp_path, monkeypatch, events):
    monkeypatch.setattr(warmup, "kernels_cached", lambda: True)
    copy("cmu_rest_1frame.bvh", tmp_path / "lib" / "rest.bvh")
    stream = io.StringIO()
    run_batch([tmp_path / "lib"], BatchOptions(out_dir=tmp_path / "out", workers=0), progress=LineProgress(stream))
    assert events == ["clip"] and "compiling" not in stream.getvalue()


def test_compile_solver_leaves_every_kernel_cached():
    warmup.compile_solver()  # on a warm cache this only loads the kernels
    assert kernels_cached()


def test_a_failed_compile_is_noted_and_the_batch_goes_on(tmp_path, monkeypatch):
    def broken():
        raise OSError("read-only file system")

    monkeypatch.setattr(warmup, "kernels_cached", lambda: False)
    monkeypatch.setattr(warmup, "compile_solver", broken)
    copy("cmu_rest_1frame.bvh", tmp_path / "lib" / "rest.bvh")
    stream = io.StringIO()
    report = run_batch(
        [tmp_path / "lib"], BatchOptions(out_dir=tmp_path / "out", workers=0), progress=LineProgress(stream)
    )
    assert report.records[0]["status"] == "ok"
    assert (
        "retarget batch: could not compile the solver ahead (OSError: read-only file system); each worker compiles it"
    ) in stream.getvalue().splitlines()
