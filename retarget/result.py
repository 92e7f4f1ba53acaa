"""The product of a retarget run, and its NPZ form.

NPZ keys (all arrays; strings as unicode arrays; documented in the README):
fps, qpos (F, nq), joint_names (J,), body_names (B,), body_parents (B,), body_pos (F, B, 3)
world [m], body_quat (F, B, 4) world (w,x,y,z), contacts (F, 2) bool (left, right),
support (F,) int (see `Support`), effector_names (E,), effector_error (F, E) [m],
effector_targets (F, E, 3) world [m], target_model (MJCF path), target_sha256, source_path,
joint_map, info_json (options and summary as JSON), and, when present, source_names (Js,),
source_parents (Js,), source_pos (F, Js, 3) world [m] of the scaled source, and com_margin (F,)
[m] (centre of mass inside the support polygon, NaN in flight).
"""

from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_write
from .errors import InvariantError, ParseError


class Support(IntEnum):
    """Which body is the fixed base of the solve in a frame."""

    PELVIS = 0  # flight: no foot planted
    LEFT = 1
    RIGHT = 2
    # Double support: the foot planted first is the base (left on a tie, see planting.plan_support),
    # the other is held by the top-priority effector.
    BOTH = 3


def _ro(a, dtype=None) -> np.ndarray:
    out = np.array(a, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class RetargetResult:
    """Motion on a target model.

    fps: frames per second [1/s].
    qpos: (F, nq) MuJoCo generalised positions in the target model's qpos order.
    joint_names: (J,) target joint names, in model order.
    body_names: (B,) target body names (body 0 = world); body_parents: (B,) parent indices.
    body_pos: (F, B, 3) world body positions [m]; body_quat: (F, B, 4) world (w,x,y,z).
    contacts: (F, 2) bool, left/right foot in contact.
    support: (F,) int `Support` code per frame.
    effector_names: (E,); effector_error: (F, E) [m]; effector_targets: (F, E, 3) world [m].
    target_model: MJCF path; target_sha256: hex digest of the MJCF bytes.
    source_*: the scaled source skeleton, world positions (F, Js, 3) [m], for side-by-side views.
    com_margin: (F,) signed distance of the centre of mass's ground projection to the support
        polygon [m], positive inside; NaN in flight (see `retarget.balance`).
    info: JSON-serialisable dict (source path, joint map, options, summary figures).
    """

    fps: float
    qpos: np.ndarray
    joint_names: tuple[str, ...]
    body_names: tuple[str, ...]
    body_parents: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    contacts: np.ndarray
    support: np.ndarray
    effector_names: tuple[str, ...]
    effector_error: np.ndarray
    effector_targets: np.ndarray
    target_model: str
    target_sha256: str
    source_path: str = ""
    joint_map: str = ""
    source_names: tuple[str, ...] = ()
    source_parents: np.ndarray | None = None
    source_pos: np.ndarray | None = None
    com_margin: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise InvariantError("RetargetResult.fps", "a positive frame rate", repr(self.fps))
        qpos = _ro(self.qpos, float)
        if qpos.ndim != 2 or qpos.shape[0] < 1:
            raise InvariantError("RetargetResult.qpos", "shape (F>=1, nq)", f"shape {qpos.shape}")
        f = qpos.shape[0]
        b = len(self.body_names)
        e = len(self.effector_names)
        expected: dict[str, tuple[np.ndarray | None, tuple[int, ...], Any]] = {
            "body_parents": (self.body_parents, (b,), np.int64),
            "body_pos": (self.body_pos, (f, b, 3), float),
            "body_quat": (self.body_quat, (f, b, 4), float),
            "contacts": (self.contacts, (f, 2), bool),
            "support": (self.support, (f,), np.int64),
            "effector_error": (self.effector_error, (f, e), float),
            "effector_targets": (self.effector_targets, (f, e, 3), float),
        }
        if self.com_margin is not None:
            expected["com_margin"] = (self.com_margin, (f,), float)
        if self.source_pos is not None:
            js = len(self.source_names)
            expected["source_pos"] = (self.source_pos, (f, js, 3), float)
            expected["source_parents"] = (self.source_parents, (js,), np.int64)
        for name, (value, shape, dtype) in expected.items():
            arr = _ro(value, dtype)
            if arr.shape != shape:
                raise InvariantError(f"RetargetResult.{name}", f"shape {shape}", f"shape {arr.shape}")
            object.__setattr__(self, name, arr)
        for name in ("qpos", "body_pos", "body_quat"):
            arr = qpos if name == "qpos" else getattr(self, name)
            if not np.all(np.isfinite(arr)):
                raise InvariantError(f"RetargetResult.{name}", "finite values", "NaN or infinite entries")
        object.__setattr__(self, "qpos", qpos)
        for name in ("joint_names", "body_names", "effector_names", "source_names"):
            object.__setattr__(self, name, tuple(str(x) for x in getattr(self, name)))

    @property
    def num_frames(self) -> int:
        return self.qpos.shape[0]


def save_npz(path: str | Path, result: RetargetResult) -> None:
    """Write `result` as NPZ, atomically (temporary file, then rename)."""
    arrays: dict[str, Any] = dict(
        fps=np.float64(result.fps),
        qpos=result.qpos,
        joint_names=np.array(result.joint_names, dtype=str),
        body_names=np.array(result.body_names, dtype=str),
        body_parents=result.body_parents,
        body_pos=result.body_pos,
        body_quat=result.body_quat,
        contacts=result.contacts,
        support=result.support,
        effector_names=np.array(result.effector_names, dtype=str),
        effector_error=result.effector_error,
        effector_targets=result.effector_targets,
        target_model=np.array(result.target_model),
        target_sha256=np.array(result.target_sha256),
        source_path=np.array(result.source_path),
        joint_map=np.array(result.joint_map),
        info_json=np.array(json.dumps(result.info)),
    )
    if result.com_margin is not None:
        arrays["com_margin"] = result.com_margin
    if result.source_pos is not None:
        arrays.update(
            source_names=np.array(result.source_names, dtype=str),
            source_parents=result.source_parents,
            source_pos=result.source_pos,
        )
    atomic_write(path, lambda handle: _savez_fast(handle, arrays))


#: zlib level of the result NPZ: doubles of a motion shrink by about a fifth at any level; level 1
#: gets within 1% of numpy's default (6) in two thirds of the time.
NPZ_COMPRESSION_LEVEL = 1


def _savez_fast(handle, arrays: dict[str, Any]) -> None:
    """`np.savez_compressed(handle, **arrays)` at `NPZ_COMPRESSION_LEVEL` (numpy fixes its level)."""
    with zipfile.ZipFile(handle, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=NPZ_COMPRESSION_LEVEL) as out:
        for name, value in arrays.items():
            with out.open(name + ".npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


REQUIRED_KEYS = (
    "fps",
    "qpos",
    "joint_names",
    "body_names",
    "body_pos",
    "contacts",
    "support",
    "effector_names",
    "effector_error",
    "target_model",
    "target_sha256",
)

#: What each key must hold: (dtype kinds, number of dimensions, may hold NaN). Kinds are numpy's:
#: f float, i/u integer, b bool, U unicode string. Shapes across keys are checked by
#: `RetargetResult` (F frames, B bodies, E effectors, Js source joints).
_STRINGS, _INTS, _NUMBERS = "U", "iu", "fiu"
KEY_SPECS: dict[str, tuple[str, int, bool]] = {
    "fps": (_NUMBERS, 0, False),
    "qpos": (_NUMBERS, 2, False),
    "joint_names": (_STRINGS, 1, False),
    "body_names": (_STRINGS, 1, False),
    "body_parents": (_INTS, 1, False),
    "body_pos": (_NUMBERS, 3, False),
    "body_quat": (_NUMBERS, 3, False),
    "contacts": ("b", 2, False),
    "support": (_INTS, 1, False),
    "effector_names": (_STRINGS, 1, False),
    "effector_error": (_NUMBERS, 2, False),
    "effector_targets": (_NUMBERS, 3, False),
    "target_model": (_STRINGS, 0, False),
    "target_sha256": (_STRINGS, 0, False),
    "source_path": (_STRINGS, 0, False),
    "joint_map": (_STRINGS, 0, False),
    "info_json": (_STRINGS, 0, False),
    "source_names": (_STRINGS, 1, False),
    "source_parents": (_INTS, 1, False),
    "source_pos": (_NUMBERS, 3, False),
    "com_margin": (_NUMBERS, 1, True),  # NaN in flight
}
_KIND_WORDS = {"U": "strings", "iu": "integers", "fiu": "numbers", "b": "booleans"}
_ZIP_DAMAGE = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, KeyError)


def _describe(arr: np.ndarray) -> str:
    return f"a {arr.ndim}-d {arr.dtype} array of shape {arr.shape}"


def _read_key(path: Path, data, key: str) -> np.ndarray:
    """One array of the archive, checked against `KEY_SPECS` (ParseError naming the key)."""
    kinds, ndim, nan_ok = KEY_SPECS[key]
    try:
        arr = data[key]
    except ValueError as exc:  # an object array: refused, loading it would run pickled code
        raise ParseError(path, f"key {key!r}: cannot be loaded ({exc})") from None
    except _ZIP_DAMAGE as exc:
        raise ParseError(path, f"key {key!r}: damaged archive member ({type(exc).__name__}: {exc})") from None
    if arr.dtype.kind not in kinds or arr.ndim != ndim:
        dims = "a scalar (0-d array)" if ndim == 0 else f"a {ndim}-d array"
        raise ParseError(path, f"key {key!r}: expected {dims} of {_KIND_WORDS[kinds]}, got {_describe(arr)}")
    if arr.dtype.kind == "f" and not nan_ok and not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0]) if arr.ndim else ()
        raise ParseError(path, f"key {key!r}: expected finite numbers, got {arr[bad]!r} at index {bad}")
    if arr.dtype.kind == "f" and nan_ok and np.any(np.isinf(arr)):
        raise ParseError(path, f"key {key!r}: expected finite numbers or NaN, got infinite entries")
    return arr


def load_npz(path: str | Path) -> RetargetResult:
    """Read an NPZ written by `save_npz`; every problem is a one-line `ParseError` naming the file
    and the key (missing, wrong type or shape, non-finite, undecodable)."""
    path = Path(path)
    from .io.limits import fps_problem, regular_file_problem

    problem = regular_file_problem(path)
    if problem is not None:
        raise ParseError(path, problem)
    if path.stat().st_size == 0:
        raise ParseError(path, "empty file (0 bytes), expected an NPZ result")
    try:
        data = np.load(path, allow_pickle=False)
    except _ZIP_DAMAGE as exc:
        raise ParseError(path, f"not a readable NPZ file ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ParseError(
            path,
            f"holds a single array ({_describe(data)}), not an NPZ archive of named arrays (a .npy file renamed .npz?)",
        )
    with data:
        missing = [k for k in REQUIRED_KEYS if k not in data.files]
        if missing:
            raise ParseError(path, f"not a retarget result: missing keys {missing}; found {sorted(data.files)}")
        arrays = {key: _read_key(path, data, key) for key in KEY_SPECS if key in data.files}
    fps = float(arrays["fps"])
    problem = fps_problem(fps)
    if problem is not None:
        raise ParseError(path, f"key 'fps': {problem}")
    support = arrays["support"]
    if support.size and not np.all(np.isin(support, [s.value for s in Support])):
        raise ParseError(
            path,
            f"key 'support': expected codes {[s.value for s in Support]}, got "
            f"{sorted(set(support.tolist()) - {s.value for s in Support})[:5]}",
        )
    try:
        info = json.loads(str(arrays.get("info_json", "{}")))
    except json.JSONDecodeError as exc:
        raise ParseError(path, f"key 'info_json': not JSON ({exc})") from None
    if not isinstance(info, dict):
        raise ParseError(path, f"key 'info_json': expected a JSON object, got {type(info).__name__}")
    source_keys = [k for k in ("source_names", "source_parents", "source_pos") if k in arrays]
    if source_keys and len(source_keys) != 3:
        raise ParseError(path, f"keys {source_keys} come without the other source_* keys; expected all three or none")
    f, b = arrays["body_pos"].shape[:2]
    e = len(arrays["effector_names"])
    get = arrays.get
    has_source = bool(source_keys)
    try:
        return RetargetResult(
            fps=fps,
            qpos=arrays["qpos"],
            joint_names=tuple(arrays["joint_names"].tolist()),
            body_names=tuple(arrays["body_names"].tolist()),
            body_parents=get("body_parents", np.full(b, -1)),
            body_pos=arrays["body_pos"],
            body_quat=get("body_quat", np.tile([1.0, 0, 0, 0], (f, b, 1))),
            contacts=arrays["contacts"],
            support=arrays["support"],
            effector_names=tuple(arrays["effector_names"].tolist()),
            effector_error=arrays["effector_error"],
            effector_targets=get("effector_targets", np.zeros((f, e, 3))),
            target_model=str(arrays["target_model"]),
            target_sha256=str(arrays["target_sha256"]),
            source_path=str(get("source_path", "")),
            joint_map=str(get("joint_map", "")),
            source_names=tuple(arrays["source_names"].tolist()) if has_source else (),
            source_parents=arrays["source_parents"] if has_source else None,
            source_pos=arrays["source_pos"] if has_source else None,
            com_margin=get("com_margin"),
            info=info,
        )
    except InvariantError as exc:  # shapes that do not agree across keys
        key = exc.what.rsplit(".", 1)[-1]
        raise ParseError(path, f"key {key!r}: expected {exc.expected}, got {exc.actual}") from None
