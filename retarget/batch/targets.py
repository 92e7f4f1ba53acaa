"""Each target model compiled once per worker process, not once per clip.

A worker runs many clips onto the same target: compiling the MJCF (MuJoCo's compiler, the
`KinematicTree` built from it) and reading its sidecar map cost tens of milliseconds, as much as
solving a short clip. `retarget_clip` is `pipeline.retarget_clip` with the (tree, target map)
pair kept per target file and map file, keyed by their resolved path, size and modification time
so that an edited file is compiled again. The tree is frozen and the pipeline only reads the
model, so clips can share them.
"""

from __future__ import annotations

from pathlib import Path

from ..io import load_clip
from ..jointmap import TargetMap, load_target_map, resolve_source_map
from ..mjcf import KinematicTree, compile_mjcf
from ..pipeline import RunOptions, RunOutput, retarget_motion
from ..resources import sample_path, skeleton_path

#: At most this many (target, map) pairs are kept (a batch normally has one).
MAX_TARGETS = 8
_targets: dict[tuple, tuple[KinematicTree, TargetMap]] = {}


def _stamp(path: str | Path | None) -> tuple | None:
    if path is None:
        return None
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return (str(path), None)  # missing: the loader reports it
    return (str(path.resolve()), stat.st_size, stat.st_mtime_ns)


def target_for(target: str | Path, map_path: str | Path | None) -> tuple[KinematicTree, TargetMap]:
    """The compiled `target` and its target map (as `load_target_map(tree, map_path)`)."""
    key = (_stamp(target), _stamp(map_path))
    if key[0][1] is None or key[1] is not None and key[1][1] is None:
        tree = compile_mjcf(target)  # a missing file: the usual error, nothing cached
        return tree, load_target_map(tree, map_path)
    if key not in _targets:
        if len(_targets) >= MAX_TARGETS:
            _targets.pop(next(iter(_targets)))
        tree = compile_mjcf(target)
        _targets[key] = (tree, load_target_map(tree, map_path))
    return _targets[key]


def retarget_clip(path: str | Path | None = None, options: RunOptions = RunOptions()) -> RunOutput:
    """`pipeline.retarget_clip` with the target compiled once per process (`target_for`)."""
    path = Path(path) if path is not None else sample_path()
    reader = {k: v for k, v in (("scale", options.scale), ("up", options.up)) if v is not None}
    if options.topic is not None and path.suffix.lower() == ".mcap":
        reader["topic"] = options.topic
    clip = load_clip(path, **reader)
    tree, target_map = target_for(Path(options.target) if options.target else skeleton_path(), options.map_path)
    source_map = resolve_source_map(clip.motion, options.map_path)
    return retarget_motion(clip.motion, source_map, tree, target_map, tree.model, options, str(path))
