"""Which clips a batch covers, and where each one's outputs go.

Inputs are files, folders (searched recursively) or glob patterns of BVH and MCAP clips. Each
clip gets a `name`: its path relative to the folder (or the glob's fixed leading folder) it
was found in, without the extension, in POSIX form; a file given directly is named by its
stem. Outputs are `OUT_DIR/<name>.<format>`, so the output tree mirrors the input tree.
"""

from __future__ import annotations

import glob
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from ..errors import RetargetError

CLIP_SUFFIXES = (".bvh", ".mcap")
GLOB_CHARS = frozenset("*?[")


@dataclass(frozen=True)
class Clip:
    """One input clip of a batch.

    source: the clip file (absolute). name: output name relative to OUT_DIR, POSIX, without
    extension (e.g. "walks/01_01"); unique within a batch.
    """

    source: Path
    name: str

    def __post_init__(self) -> None:
        if not self.name or PurePosixPath(self.name).is_absolute() or ".." in PurePosixPath(self.name).parts:
            raise RetargetError(f"clip name must be a relative path inside the output folder, got {self.name!r}")

    def output(self, out_dir: Path, fmt: str) -> Path:
        """The output file of format `fmt` ("npz", "bvh", "mcap")."""
        return out_dir / f"{self.name}.{fmt}"


def is_clip(path: Path) -> bool:
    return path.is_file() and path.suffix.lower() in CLIP_SUFFIXES


def _inside(path: Path, folder: Path | None) -> bool:
    return folder is not None and path.is_relative_to(folder)


def _fixed_prefix(pattern: str) -> Path:
    """The leading folder of a glob pattern that has no wildcard in it."""
    parts = []
    for part in Path(pattern).parts:
        if GLOB_CHARS & set(part):
            break
        parts.append(part)
    return Path(*parts) if parts else Path(".")


def _expand(item: str, exclude: Path | None) -> list[tuple[Path, str]]:
    """(absolute clip path, name before collision handling) for one input."""
    path = Path(item)
    if path.is_dir():
        root = path.resolve()
        found = sorted(p for p in root.rglob("*") if is_clip(p) and not _inside(p.resolve(), exclude))
        return [(p.resolve(), p.relative_to(root).with_suffix("").as_posix()) for p in found]
    if path.is_file():
        if path.suffix.lower() not in CLIP_SUFFIXES:
            raise RetargetError(
                f"{item}: not a clip (expected {', '.join(CLIP_SUFFIXES)}), got {path.suffix or 'no extension'}"
            )
        return [(path.resolve(), path.stem)]
    if GLOB_CHARS & set(item):
        root = _fixed_prefix(item).resolve()
        found = sorted(Path(p).resolve() for p in glob.glob(item, recursive=True))
        clips = [p for p in found if is_clip(p) and not _inside(p, exclude)]
        if not clips:
            raise RetargetError(f"{item}: the pattern matches no {' or '.join(CLIP_SUFFIXES)} file")
        return [(p, p.relative_to(root).with_suffix("").as_posix()) for p in clips]
    raise RetargetError(f"{item}: no such file or folder")


def unique_names(pairs: Iterable[tuple[Path, str]]) -> list[Clip]:
    """Clips with distinct names: among clips sharing a name, the one whose source sorts first
    keeps it and the others get "-2", "-3", ... (by source order), skipping names already taken."""
    pairs = list(pairs)
    taken = {name for _, name in pairs}
    groups: dict[str, list[Path]] = {}
    for source, name in pairs:
        groups.setdefault(name, []).append(source)
    renamed: dict[tuple[Path, str], str] = {}
    for name, sources in groups.items():
        k = 1
        for source in sorted(sources)[1:]:
            k += 1
            while f"{name}-{k}" in taken:
                k += 1
            taken.add(f"{name}-{k}")
            renamed[(source, name)] = f"{name}-{k}"
    return [Clip(source, renamed.get((source, name), name)) for source, name in pairs]


def discover_clips(inputs: Sequence[str | Path], exclude: str | Path | None = None) -> list[Clip]:
    """Every clip of `inputs` once (by absolute path), in input order; files under `exclude`
    (the output folder, which may lie inside an input folder) are left out.

    Raises RetargetError for an input that does not exist, a file that is not a clip, a pattern
    matching nothing, or when no clip is found at all.
    """
    exclude_dir = Path(exclude).resolve() if exclude is not None else None
    seen: set[Path] = set()
    pairs = []
    for item in inputs:
        for source, name in _expand(str(item), exclude_dir):
            if source not in seen:
                seen.add(source)
                pairs.append((source, name))
    if not pairs:
        raise RetargetError(f"no {' or '.join(CLIP_SUFFIXES)} clip found in {', '.join(map(str, inputs))}")
    return unique_names(pairs)
