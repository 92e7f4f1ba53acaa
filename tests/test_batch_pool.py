"""The local process pool: same results as in-process, and a clean Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from batch_clips import CMU_SAMPLE, REPO, copy, cut_bvh, npz_qpos
from retarget.batch import BatchOptions, file_sha256, run_batch

VOLATILE = ("time_s", "frames_per_s")


def stable(records) -> list[dict]:
    """Records without timings; outputs by name only (the NPZ's info holds the run's timing)."""
    return [{k: (sorted(v) if k == "outputs" else v) for k, v in r.items() if k not in VOLATILE}
            for r in records]


def test_pool_of_two_equals_in_process_run(tmp_path):
    lib = tmp_path / "lib"
    copy("mixamo_free_lf.bvh", lib / "mixamo" / "free.bvh")
    cut_bvh(CMU_SAMPLE, lib / "cmu" / "walk120.bvh", 120)
    copy("chain_no_endsite.bvh", lib / "chain.bvh")
    inline = run_batch([lib], BatchOptions(out_dir=tmp_path / "inline", workers=0))
    pooled = run_batch([lib], BatchOptions(out_dir=tmp_path / "pool", workers=2))
    assert stable(pooled.records) == stable(inline.records)
    assert [r["status"] for r in pooled.records] == ["error", "ok", "ok"]
    for name in ("mixamo/free", "cmu/walk120"):
        np.testing.assert_array_equal(npz_qpos(tmp_path / "pool" / f"{name}.npz"),
                                      npz_qpos(tmp_path / "inline" / f"{name}.npz"))
    assert pooled.records[1]["frames"] == 119  # the CMU T-pose added at frame 0 is dropped


def test_ctrl_c_keeps_finished_outputs_only_and_exits_130(tmp_path):
    lib = tmp_path / "lib"
    clips = 12
    for k in range(clips):
        copy("mixamo_free_lf.bvh", lib / f"clip{k:02d}.bvh")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    process = subprocess.Popen(
        [sys.executable, "-m", "retarget_cli.main", "batch", str(lib), "-o", str(out), "--workers", "1",
         "--format", "npz,bvh"], cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "manifest.json").exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)  # right after the first clip finished
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr

    manifest = json.loads((out / "manifest.json").read_text())["clips"]
    assert 1 <= len(manifest) < clips
    finished = {Path(p) for entry in manifest.values() for p in entry["outputs"]}
    present = {p.relative_to(out) for p in out.rglob("*") if p.is_file()} - {Path("manifest.json")}
    assert present == finished  # nothing else: no temporary, partial or staged file
    for entry in manifest.values():
        for relative, digest in entry["outputs"].items():
            assert file_sha256(out / relative) == digest
    assert not (out / ".retarget-partial").exists()
