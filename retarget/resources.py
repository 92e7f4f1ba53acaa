"""Files shipped with the package: target skeletons, joint maps and sample clips.

In a source checkout these are the top-level `skeletons/` and `mocap_samples/` folders; an
installed package carries them as `retarget._skeletons` and `retarget._samples`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import UnknownNameError

DEFAULT_TARGET = "humanoid.xml"
DEFAULT_SAMPLE = "cmu_01_01_walk.bvh"


_CHECKOUT = Path(__file__).resolve().parent.parent


def _folder(checkout_name: str, package: str) -> Path:
    local = _CHECKOUT / checkout_name
    if local.is_dir():
        return local
    return Path(str(resources.files(package)))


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
