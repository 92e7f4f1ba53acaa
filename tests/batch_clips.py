"""Small clip libraries for the batch tests (built in tmp_path from tests/data and the sample)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
CMU_SAMPLE = REPO / "mocap_samples" / "cmu_01_01_walk.bvh"


def cut_bvh(source: Path, dest: Path, frames: int) -> Path:
    """The first `frames` frames of a BVH (its `Frames:` line rewritten)."""
    lines = source.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip().startswith("Frames:"))
    body = lines[at + 2 : at + 2 + frames]  # after "Frames:" and "Frame Time:"
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text("\n".join([*lines[:at], f"Frames: {len(body)}", lines[at + 1], *body]) + "\n")
    return dest


def broken_bvh(dest: Path) -> Path:
    """A BVH cut off inside its hierarchy: cannot be read."""
    text = (DATA / "biovision_2frames.bvh").read_text()
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(text[: len(text) // 3])
    return dest


def copy(name: str, dest: Path) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(DATA / name, dest)
    return dest


def copies_of_one_clip(lib: Path, count: int, name: str = "mixamo_free_lf.bvh") -> Path:
    """lib/ with `count` copies of one test clip (clip00.bvh, clip01.bvh, ...)."""
    for k in range(count):
        copy(name, lib / f"clip{k:02d}.bvh")
    return lib


def small_library(root: Path) -> Path:
    """root/ with good clips in a sub-folder, a 1-frame CMU rest pose and an unmappable chain."""
    copy("mixamo_free_lf.bvh", root / "mixamo" / "free.bvh")
    copy("cmu_rest_1frame.bvh", root / "cmu_rest.bvh")
    copy("chain_no_endsite.bvh", root / "chain.bvh")
    return root


def npz_qpos(path: Path) -> np.ndarray:
    with np.load(path, allow_pickle=False) as data:
        return data["qpos"].copy()


#: Test-only markers in a clip's file name, recognised by `dying_work` (never installed:
#: it lives in tests/ and runs only where a test puts it in place of `process_clip`).
DIE_ALWAYS = "sigkill-always"
DIE_ONCE = "sigkill-once"


def attempts_log(source: str | Path) -> Path:
    return Path(source).with_suffix(".attempts")


def dying_work(job):
    """`process_clip`, except that a clip named with DIE_ALWAYS kills its own worker with
    SIGKILL on every attempt, and one named with DIE_ONCE on its first attempt only; each
    attempt appends the worker's pid to `attempts_log(source)`."""
    import os
    import signal

    from retarget.batch.job import process_clip

    name = Path(job.source).name
    if DIE_ALWAYS in name or DIE_ONCE in name:
        log = attempts_log(job.source)
        first = not log.exists()
        with open(log, "a") as stream:
            stream.write(f"{os.getpid()}\n")
        if DIE_ALWAYS in name or first:
            os.kill(os.getpid(), signal.SIGKILL)
    return process_clip(job)


def quick_work(job):
    """A stand-in for `process_clip` that does no retargeting (pool mechanics only)."""
    import os
    import signal

    name = Path(job.source).name
    if DIE_ALWAYS in name:
        os.kill(os.getpid(), signal.SIGKILL)
    return {"clip": job.name, "source": job.source, "status": "ok", "message": "", "worker_pid": os.getpid()}


def collector_work(job):
    """A stand-in for `process_clip` that reports the worker's garbage collector: whether it
    runs and how many objects are frozen (`gc.freeze`)."""
    import gc

    return {"clip": job.name, "status": "ok", "gc_enabled": gc.isenabled(), "frozen": gc.get_freeze_count()}
