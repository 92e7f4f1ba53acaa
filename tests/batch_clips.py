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
    body = lines[at + 2: at + 2 + frames]  # after "Frames:" and "Frame Time:"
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


def small_library(root: Path) -> Path:
    """root/ with good clips in a sub-folder, a 1-frame CMU rest pose and an unmappable chain."""
    copy("mixamo_free_lf.bvh", root / "mixamo" / "free.bvh")
    copy("cmu_rest_1frame.bvh", root / "cmu_rest.bvh")
    copy("chain_no_endsite.bvh", root / "chain.bvh")
    return root


def npz_qpos(path: Path) -> np.ndarray:
    with np.load(path, allow_pickle=False) as data:
        return data["qpos"].copy()
