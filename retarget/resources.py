"""Files shipped with the package: target skeletons, joint maps and sample clips.

In a source checkout these are the top-level `skeletons/` and `mocap_samples/` folders; an
installed package carries them as `retarget._skeletons` and `retarget._samples`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import ResourceMissingError, UnknownNameError

DEFAULT_TARGET = "humanoid.xml"
DEFAULT_SAMPLE = "cmu_01_01_walk.bvh"


_CHECKOUT = Path(__file__).resolve().parent.parent


def _folder(checkout_name: str, package: str) -> Path:
    local = _CHECKOUT / checkout_name
    if (local / "__init__.py").is_file():
        return local
    # The data folders are regular packages (they have an `__init__.py`), so `files` is a real
    # folder on disk for a wheel, an sdist and an editable install alike.
    folder = resources.files(package)
    if not isinstance(folder, Path) or not folder.is_dir():
        raise ResourceMissingError(
            f"the installed package has no data folder {package!r} ({folder!r}); reinstall retarget"
        )
    return folder


def skeletons_dir() -> Path:
    return _folder("skeletons", "retarget._skeletons")


def samples_dir() -> Path:
    return _folder("mocap_samples", "retarget._samples")


def _pick(folder: Path, name: str, kind: str, pattern: str) -> Path:
    path = folder / name
    if not path.is_file():
        raise UnknownNameError(kind, name, sorted(p.name for p in folder.glob(pattern)))
    return path


def skeleton_path(name: str = DEFAULT_TARGET) -> Path:
    """Path of a bundled target MJCF (or its TOML sidecar) by file name."""
    return _pick(skeletons_dir(), name, "bundled skeleton", "*.*")


def sample_path(name: str = DEFAULT_SAMPLE) -> Path:
    """Path of a bundled sample clip by file name."""
    return _pick(samples_dir(), name, "bundled sample", "*.*")
