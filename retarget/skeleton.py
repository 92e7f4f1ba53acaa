"""Source skeletons and their motion, as frozen, validated, array-backed dataclasses.

A `Skeleton` is a tree of joints with fixed offsets; End Sites are kept as joints flagged
`end_site` (they carry no rotation of their own but have a position worth tracking). A `Motion`
is a whole clip on a skeleton: arrays with a leading frame axis, never lists of frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InvariantError, UnknownNameError


def _frozen(array: np.ndarray, dtype=float) -> np.ndarray:
    out = np.array(array, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


def _check_shape(what: str, array: np.ndarray, shape: tuple) -> None:
    ok = array.ndim == len(shape) and all(s is None or a == s for a, s in zip(array.shape, shape))
    if not ok:
        expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InvariantError(what, f"shape {expected}", f"shape {array.shape}")


def _check_finite(what: str, array: np.ndarray) -> None:
    if not np.all(np.isfinite(array)):
        bad = int(np.count_nonzero(~np.isfinite(array)))
        raise InvariantError(what, "finite values", f"{bad} NaN or infinite entries")


@dataclass(frozen=True)
class Skeleton:
    """A joint tree.

    names: (J,) unique joint names; End Sites get names like ``"LeftToeBase_end"``.
    parents: (J,) parent index, -1 for the single root; ``parents[j] < j`` (topological order).
    offsets: (J, 3) rest position of each joint in its parent's frame [m], Z-up.
    end_site: (J,) True for End Site pseudo-joints (leaves without rotation channels).
    """

    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    end_site: np.ndarray = field(default=None)  # type: ignore[arg-type]  # None: no end sites (zeros)

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        object.__setattr__(self, "names", names)
        n = len(names)
        if n == 0:
            raise InvariantError("Skeleton.names", "at least one joint", "none")
        if len(set(names)) != n:
            dupes = sorted({x for x in names if names.count(x) > 1})
            raise InvariantError("Skeleton.names", "unique names", f"duplicates {dupes}")
        parents = _frozen(self.parents, dtype=np.int64)
        offsets = _frozen(self.offsets)
        end_site = _frozen(np.zeros(n, bool) if self.end_site is None else self.end_site, dtype=bool)
        _check_shape("Skeleton.parents", parents, (n,))
        _check_shape("Skeleton.offsets", offsets, (n, 3))
        _check_shape("Skeleton.end_site", end_site, (n,))
        _check_finite("Skeleton.offsets", offsets)
        if parents[0] != -1 or np.any(parents[1:] < 0):
            raise InvariantError("Skeleton.parents", "one root at index 0 (-1)", str(parents.tolist()))
        if np.any(parents[1:] >= np.arange(1, n)):
            raise InvariantError("Skeleton.parents", "parents[j] < j", str(parents.tolist()))
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "end_site", end_site)

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of joint `name`; raises `UnknownNameError` listing the valid names."""
        try:
            return self.names.index(name)
        except ValueError:
            raise UnknownNameError("joint", name, self.names) from None

    def children(self, joint: int) -> list[int]:
        return [int(c) for c in np.flatnonzero(self.parents == joint)]

    def ancestors(self, joint: int) -> list[int]:
        """The joints above `joint`, nearest first, ending with the root (`joint` excluded)."""
        return self.chain_to_root(joint)[1:]

    def chain_to_root(self, joint: int) -> list[int]:
        """Joint indices from `joint` up to the root, inclusive (`joint`, then its ancestors)."""
        chain = [joint]
        while self.parents[chain[-1]] >= 0:
            chain.append(int(self.parents[chain[-1]]))
        return chain


@dataclass(frozen=True)
class Motion:
    """A clip: a skeleton moving over F frames.

    skeleton: the joint tree.
    fps: frames per second [1/s], > 0.
    root_translation: (F, 3) world position of the root joint [m], Z-up.
    local_rotations: (F, J, 4) rotation of each joint relative to its parent, (w, x, y, z);
        identity for End Sites.
    local_translations: optional (F, J, 3) per-frame joint offsets in the parent frame [m] that
        replace `skeleton.offsets` (BVH position channels on non-root joints); None when the
        offsets are fixed.
    """

    skeleton: Skeleton
    fps: float
    root_translation: np.ndarray
    local_rotations: np.ndarray
    local_translations: np.ndarray | None = None

    def __post_init__(self) -> None:
        fps = float(self.fps)
        if not np.isfinite(fps) or fps <= 0:
            raise InvariantError("Motion.fps", "a positive frame rate", repr(self.fps))
        object.__setattr__(self, "fps", fps)
        j = self.skeleton.num_joints
        root = _frozen(self.root_translation)
        rot = np.array(self.local_rotations, dtype=float)
        if root.ndim != 2 or root.shape[0] < 1:
            raise InvariantError("Motion.root_translation", "shape (F>=1, 3)", f"shape {root.shape}")
        f = root.shape[0]
        _check_shape("Motion.root_translation", root, (f, 3))
        _check_shape("Motion.local_rotations", rot, (f, j, 4))
        _check_finite("Motion.root_translation", root)
        _check_finite("Motion.local_rotations", rot)
        norms = np.linalg.norm(rot, axis=-1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            raise InvariantError(
                "Motion.local_rotations", "unit quaternions", f"norms in [{norms.min()}, {norms.max()}]"
            )
        rot /= norms[..., None]
        object.__setattr__(self, "root_translation", root)
        object.__setattr__(self, "local_rotations", _frozen(rot))
        if self.local_translations is not None:
            trans = _frozen(self.local_translations)
            _check_shape("Motion.local_translations", trans, (f, j, 3))
            _check_finite("Motion.local_translations", trans)
            object.__setattr__(self, "local_translations", trans)

    @property
    def num_frames(self) -> int:
        return self.root_translation.shape[0]

    @property
    def duration_s(self) -> float:
        return self.num_frames / self.fps

    def frames(self, index: slice | np.ndarray) -> Motion:
        """The clip at frames `index` (a slice, or (K,) frame indices), same skeleton and rate."""
        lt = None if self.local_translations is None else self.local_translations[index]
        return Motion(self.skeleton, self.fps, self.root_translation[index], self.local_rotations[index], lt)

    def offsets_per_frame(self) -> np.ndarray:
        """(F, J, 3) joint offsets in the parent frame [m], per frame."""
        if self.local_translations is not None:
            return np.array(self.local_translations)
        return np.broadcast_to(self.skeleton.offsets, (self.num_frames,) + self.skeleton.offsets.shape).copy()
