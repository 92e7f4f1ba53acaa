"""Each target model compiled once per worker process, not once per clip.

A worker runs many clips onto the same target: preparing it (`mjcf.prepare_target`: MuJoCo's
compiler, a free joint added, turned upright), the `KinematicTree` built from it and its target
map cost milliseconds to tens of milliseconds per clip. `retarget_clip` is
`pipeline.retarget_clip` with that kept per target file, up axis and map file, keyed by their resolved path, size and modification time
so that an edited file is compiled again. The tree is frozen and the pipeline only reads the
model, so clips can share them.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import mujoco

from ..io import load_clip
from ..jointmap import TargetMap, load_target_map, resolve_source_map
from ..mjcf import KinematicTree, TargetPrep, prepare_target
from ..pipeline import RunOptions, RunOutput, retarget_motion
from ..resources import sample_path, skeleton_path

#: At most this many (target, map) pairs are kept (a batch normally has one).
MAX_TARGETS = 8
_targets: dict[tuple, tuple[mujoco.MjModel, TargetPrep, KinematicTree, TargetMap]] = {}


def _stamp(path: str | Path | None) -> tuple | None:
    if path is None:
        return None
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return (str(path), None)  # missing: the loader reports it
    return (str(path.resolve()), stat.st_size, stat.st_mtime_ns)


def _load(target: Path, up: str | None, map_path) -> tuple[mujoco.MjModel, TargetPrep, KinematicTree, TargetMap]:
    model, prep = prepare_target(target, up)
    tree = KinematicTree.from_model(model, str(target.resolve()), hashlib.sha256(target.read_bytes()).hexdigest())
    return model, prep, tree, load_target_map(tree, map_path, model)


def target_for(target: str | Path, up: str | None, map_path: str | Path | None
               ) -> tuple[mujoco.MjModel, TargetPrep, KinematicTree, TargetMap]:
    """(model, prep, tree, target map) of `target` as `pipeline.retarget_clip` builds them."""
    target = Path(target)
    key = (_stamp(target), up, _stamp(map_path))
    if key[0][1] is None or key[2] is not None and key[2][1] is None:
        return _load(target, up, map_path)  # a missing file: the usual error, nothing cached
    if key not in _targets:
        if len(_targets) >= MAX_TARGETS:
            _targets.pop(next(iter(_targets)))
        _targets[key] = _load(target, up, map_path)
    return _targets[key]


def retarget_clip(path: str | Path | None = None, options: RunOptions = RunOptions()) -> RunOutput:
    """`pipeline.retarget_clip` with the target prepared once per process (`target_for`)."""
    path = Path(path) if path is not None else sample_path()
    reader = {k: v for k, v in (("scale", options.scale), ("up", options.up)) if v is not None}
    if options.topic is not None and path.suffix.lower() == ".mcap":
        reader["topic"] = options.topic
    clip = load_clip(path, **reader)
    target = Path(options.target) if options.target else skeleton_path()
    model, prep, tree, target_map = target_for(target, options.target_up, options.map_path)
    source_map = resolve_source_map(clip.motion, options.map_path)
    out = retarget_motion(clip.motion, source_map, tree, target_map, model, options, str(path))
    summary = {**out.summary, "target": prep.describe()}
    info = {**out.result.info, "target_prep": prep.describe(), "summary": summary}
    return replace(out, result=replace(out.result, info=info), summary=summary)
