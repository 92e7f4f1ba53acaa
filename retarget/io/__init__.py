"""Reading and writing clips; conversion to the package's conventions happens in here only."""

from __future__ import annotations

from pathlib import Path

from ..errors import UnknownNameError

SUPPORTED_EXTENSIONS = (".bvh", ".mcap")


def load_clip(path: str | Path, **options):
    """Read a clip by its extension: `.bvh` -> `load_bvh` (options `scale`, `up`), `.mcap` ->
    `retarget.io.mcap.load_mcap`. Returns the reader's clip object (with `.skeleton`, `.motion`)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".bvh":
        from .bvh import load_bvh

        return load_bvh(path, **options)
    if suffix == ".mcap":
        from .mcap import load_mcap  # imported lazily: only MCAP users pay for its dependencies

        return load_mcap(path, **options)
    raise UnknownNameError("clip file extension", suffix or str(path), SUPPORTED_EXTENSIONS)
