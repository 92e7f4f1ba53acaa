"""Reading and writing clips; conversion to the package's conventions happens in here only."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvariantError, UnknownNameError

SUPPORTED_EXTENSIONS = (".bvh", ".mcap")


def load_clip(path: str | Path, **options):
    """Read a clip by its extension, returning the reader's clip (`.skeleton`, `.motion`, ...).

    `.bvh` -> `retarget.io.bvh.load_bvh` (options `scale`, `up`); `.mcap` ->
    `retarget.io.mcap.load_mcap` (options `scale`, `topic`; `up` may only be "Z").
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".bvh":
        from .bvh import load_bvh

        return load_bvh(path, **options)
    if suffix == ".mcap":
        from .mcap import load_mcap  # imported lazily: only MCAP users pay for its dependencies

        up = options.pop("up", None)
        if up is not None and up.upper() != "Z":
            raise InvariantError("up axis of an MCAP clip", "Z (Foxglove's convention)", repr(up))
        return load_mcap(path, **options)
    raise UnknownNameError("clip file extension", suffix or str(path), SUPPORTED_EXTENSIONS)
