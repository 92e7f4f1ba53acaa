"""Each target model compiled once per worker process, not once per clip.

A worker runs many clips onto the same target: preparing it (`mjcf.prepare_target`: MuJoCo's
compiler, a free joint added, turned upright), the `KinematicTree` built from it and its target
map cost milliseconds to tens of milliseconds per clip. `target_for` keeps the
`pipeline.load_target` of each target file, up axis and map file, keyed by their resolved path,
size and modification time so that an edited file is compiled again. The tree is frozen and the
pipeline only reads the model, so clips can share them.
"""

from __future__ import annotations

from pathlib import Path

from ..pipeline import LoadedTarget, load_target

#: At most this many (target, map) pairs are kept (a batch normally has one).
MAX_TARGETS = 8
_targets: dict[tuple, LoadedTarget] = {}


def _stamp(path: str | Path) -> tuple:
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return (str(path), None)  # missing: the loader reports it
    return (str(path.resolve()), stat.st_size, stat.st_mtime_ns)


def target_for(target: str | Path, up: str | None, map_path: str | Path | None) -> LoadedTarget:
    """`pipeline.load_target(target, up, map_path)`, loaded once per process."""
    target = Path(target)
    target_stamp = _stamp(target)
    map_stamp = _stamp(map_path) if map_path is not None else None
    key = (target_stamp, up, map_stamp)
    if target_stamp[1] is None or map_stamp is not None and map_stamp[1] is None:
        return load_target(target, up, map_path)  # a missing file: the usual error, nothing cached
    if key not in _targets:
        if len(_targets) >= MAX_TARGETS:
            _targets.pop(next(iter(_targets)))
        _targets[key] = load_target(target, up, map_path)
    return _targets[key]
