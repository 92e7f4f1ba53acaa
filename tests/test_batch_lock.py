"""One batch per output folder: the lock, its message, and a stale lock file that does not block."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest
from batch_clips import REPO, copies_of_one_clip

from retarget.batch import OutputLock, OutputLockedError
from retarget.batch.lock import LOCK_NAME, fcntl

pytestmark = pytest.mark.skipif(fcntl is None, reason="no fcntl: batches do not lock on this platform")


def test_second_lock_on_a_folder_is_refused_naming_the_holder(tmp_path):
    with OutputLock(tmp_path):
        holder = json.loads((tmp_path / LOCK_NAME).read_text())
        assert holder["pid"] == os.getpid() and holder["host"] == socket.gethostname()
        with pytest.raises(OutputLockedError) as refused:
            OutputLock(tmp_path).acquire()  # a second open file: flock refuses it, in this process too
        message = str(refused.value)
        assert message.startswith(f"{tmp_path}: another retarget batch is writing into this folder")
        assert f"pid {os.getpid()} on {socket.gethostname()}, started {holder['started']}" in message
        assert "\n" not in message
    assert not (tmp_path / LOCK_NAME).exists()  # released: the file is gone
    with OutputLock(tmp_path):  # and the folder can be locked again
        pass


def test_lock_file_left_by_a_dead_holder_does_not_block(tmp_path):
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": 999999, "host": "gone", "started": "yesterday"}))
    with OutputLock(tmp_path):
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()


def test_two_batch_processes_on_one_folder(tmp_path):
    clips = 10
    lib = copies_of_one_clip(tmp_path / "lib", clips)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "retarget_cli.main", "batch", str(lib), "-o", str(out), "--workers", "1"]
    first = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        lock_file = out / LOCK_NAME
        deadline = time.monotonic() + 60
        holder = None
        while holder is None and first.poll() is None and time.monotonic() < deadline:
            try:
                holder = json.loads(lock_file.read_text())
            except (OSError, ValueError):
                time.sleep(0.01)
        assert holder is not None and holder["pid"] == first.pid

        second = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=120)
        assert first.poll() is None, "the first batch ended before the second started: nothing was tested"
        assert second.returncode == 2
        assert second.stderr.count("\n") == 1 and "Traceback" not in second.stderr
        assert (
            f"retarget batch: error: {out.resolve()}: another retarget batch is writing into this folder "
            f"(pid {first.pid} on {socket.gethostname()}, started {holder['started']})"
        ) in second.stderr
        first.kill()  # SIGKILL: its lock file stays behind, its lock does not
        first.wait(timeout=10)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait(timeout=10)
    assert lock_file.exists()

    third = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert third.returncode == 0, third.stderr
    assert len(json.loads((out / "manifest.json").read_text())["clips"]) == clips
    assert not lock_file.exists() and not list(out.glob(".retarget-partial*"))
