"""The local process pool: same results as in-process, a clean Ctrl-C, a worker that dies costs
only its own clip, and a batch killed outright takes its workers with it."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from batch_clips import (
    CMU_SAMPLE,
    DIE_ALWAYS,
    DIE_ONCE,
    REPO,
    attempts_log,
    copies_of_one_clip,
    copy,
    cut_bvh,
    dying_work,
    npz_qpos,
    quick_work,
)

from retarget.batch import BatchOptions, ClipJob, WorkerPool, file_sha256, run_batch
from retarget.batch import job as job_module
from retarget.batch.pool import death_message
from retarget.errors import RetargetError

VOLATILE = ("time_s", "frames_per_s")


def stable(records) -> list[dict]:
    """Records without timings; outputs by name only (the NPZ's info holds the run's timing)."""
    return [{k: (sorted(v) if k == "outputs" else v) for k, v in r.items() if k not in VOLATILE} for r in records]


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
        np.testing.assert_array_equal(
            npz_qpos(tmp_path / "pool" / f"{name}.npz"), npz_qpos(tmp_path / "inline" / f"{name}.npz")
        )
    assert pooled.records[1]["frames"] == 119  # the CMU T-pose added at frame 0 is dropped


def test_ctrl_c_keeps_finished_outputs_only_and_exits_130(tmp_path):
    clips = 12
    lib = copies_of_one_clip(tmp_path / "lib", clips)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "retarget_cli.main",
            "batch",
            str(lib),
            "-o",
            str(out),
            "--workers",
            "1",
            "--format",
            "npz,bvh",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A suite started in the background inherits SIGINT ignored, and Python then installs no
        # handler for it: the batch must get the default disposition, as from a terminal.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 300  # on a cold numba cache the solver is compiled first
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
    assert not list(out.glob(".retarget-partial*"))


def test_a_killed_worker_costs_only_its_clip_which_is_retried_once(tmp_path, monkeypatch):
    monkeypatch.setattr(job_module, "process_clip", dying_work)  # sent to the workers by reference
    lib = tmp_path / "lib"
    names = ["a", f"b-{DIE_ALWAYS}", "c", f"d-{DIE_ONCE}", "e", "f"]
    for name in names:
        copy("mixamo_free_lf.bvh", lib / f"{name}.bvh")
    out = tmp_path / "out"
    report = run_batch([lib], BatchOptions(out_dir=out, workers=2))
    records = {r["clip"]: r for r in report.records}

    killed = records[f"b-{DIE_ALWAYS}"]
    assert killed["status"] == "error" and report.exit_code == 2
    assert killed["message"].startswith("worker process died (killed by SIGKILL) on each of 2 attempts")
    pids = attempts_log(lib / f"b-{DIE_ALWAYS}.bvh").read_text().split()
    assert len(pids) == 2 and pids[0] != pids[1]  # retried once, in a new worker
    assert not list(out.glob(f"b-{DIE_ALWAYS}.*"))

    assert len(attempts_log(lib / f"d-{DIE_ONCE}.bvh").read_text().split()) == 2
    for name in ["a", "c", f"d-{DIE_ONCE}", "e", "f"]:  # the others, also the retried one, ran normally
        assert records[name]["status"] == "ok" and records[name]["frames"] == 69, records[name]
        assert (out / f"{name}.npz").is_file()
    manifest = json.loads((out / "manifest.json").read_text())["clips"]
    assert sorted(manifest) == ["a", "c", f"d-{DIE_ONCE}", "e", "f"]
    assert not list(out.glob(".retarget-partial*"))


def _jobs(tmp_path, names) -> list[ClipJob]:
    return [
        ClipJob(
            name=n,
            source=str(tmp_path / f"{n}.bvh"),
            outputs=(),
            out_dir=str(tmp_path),
            staging=str(tmp_path / "staging" / n),
        )
        for n in names
    ]


def test_pool_mechanics_every_clip_once_and_a_dead_worker_replaced(tmp_path):
    names = [f"c{k}" for k in range(7)] + [f"x-{DIE_ALWAYS}"]
    done: list[tuple[str, dict]] = []
    WorkerPool(3, quick_work).run(_jobs(tmp_path, names), lambda job, record: done.append((job.name, record)))
    assert sorted(name for name, _ in done) == sorted(names)  # each reported exactly once
    by_name = dict(done)
    assert by_name[f"x-{DIE_ALWAYS}"]["message"].startswith("worker process died (killed by SIGKILL)")
    assert all(by_name[n]["status"] == "ok" for n in names[:-1])
    assert len({by_name[n]["worker_pid"] for n in names[:-1]}) <= 3 + 2  # at most the two replacements


def test_a_worker_that_cannot_start_is_one_clear_error(tmp_path, monkeypatch):
    import types

    # A work function the spawned worker cannot import: every worker dies before it is ready.
    module = types.ModuleType("retarget_test_only_missing_module")
    exec("def work(job):\n    return {}", module.__dict__)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    with pytest.raises(RetargetError, match=r"a batch worker could not start: worker process died \(exit code 1\)"):
        WorkerPool(1, module.work).run(_jobs(tmp_path, ["a"]), lambda job, record: None)


def test_death_message_names_the_signal_or_the_exit_code():
    assert death_message(-9) == "worker process died (killed by SIGKILL)"
    assert death_message(-11) == "worker process died (killed by SIGSEGV)"
    assert death_message(3) == "worker process died (exit code 3)"


def _children(pid: int) -> set[int]:
    """Live (not zombie) child processes of `pid`, from /proc."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigkill_of_the_batch_ends_its_workers_and_leaves_only_listed_outputs(tmp_path):
    clips = 8
    lib = copies_of_one_clip(tmp_path / "lib", clips)
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "retarget_cli.main",
        "batch",
        str(lib),
        "-o",
        str(out),
        "--workers",
        "2",
        "--format",
        "npz,bvh",
    ]
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300  # on a cold numba cache the solver is compiled first
    while not (out / "manifest.json").exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    children = _children(process.pid)
    process.kill()  # SIGKILL: no handler, no cleanup in the batch process
    process.wait(timeout=10)
    assert len(children) >= 2, children  # the two workers (and multiprocessing's resource tracker)

    deadline = time.monotonic() + 5
    while any(map(_alive, children)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in children if _alive(pid)]

    manifest = json.loads((out / "manifest.json").read_text())["clips"]
    assert 1 <= len(manifest) < clips
    listed = {relative: digest for entry in manifest.values() for relative, digest in entry["outputs"].items()}
    outputs = [
        p
        for p in out.rglob("*")
        if p.is_file()
        and p.suffix in (".npz", ".bvh")
        and not p.relative_to(out).parts[0].startswith(".retarget-partial")
    ]
    assert outputs
    for path in outputs:  # everything published is listed, with its bytes
        assert listed.get(path.relative_to(out).as_posix()) == file_sha256(path), path

    again = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)  # not blocked
    assert again.returncode == 0, again.stderr
    assert {p.name for p in out.iterdir()} == (
        {f"clip{k:02d}.{fmt}" for k in range(clips) for fmt in ("npz", "bvh")}
        | {"manifest.json", "summary.csv", "summary.json"}
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_parent_watch_thread_alone_ends_an_orphaned_worker(tmp_path):
    # The fallback for systems without PR_SET_PDEATHSIG: a middle process starts a child that
    # only runs watch_parent (no death signal requested), prints its pid, then is SIGKILLed.
    child_code = (
        "import os, sys, time; from retarget.batch.pool import watch_parent; "
        "watch_parent(int(sys.argv[1])); print('watching', flush=True); time.sleep(120)"
    )
    middle_code = (
        "import os, subprocess, sys, time; "
        f"c = subprocess.Popen([sys.executable, '-c', {child_code!r}, str(os.getpid())], "
        "stdout=subprocess.PIPE, text=True); "
        "c.stdout.readline(); print(c.pid, flush=True); time.sleep(120)"
    )
    middle = subprocess.Popen([sys.executable, "-c", middle_code], cwd=REPO, stdout=subprocess.PIPE, text=True)
    try:
        child = int(middle.stdout.readline())
        assert _alive(child)
    finally:
        middle.kill()
        middle.wait(timeout=10)
    deadline = time.monotonic() + 5
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    survived = _alive(child)
    if survived:
        os.kill(child, signal.SIGKILL)
    assert not survived
