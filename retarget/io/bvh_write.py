"""Write any `Skeleton` + `Motion` as BVH, by default in Blender's importer conventions (Y-up, cm).

Written atomically: a temporary file beside the target, then `os.replace`, so a failure never
leaves a half-written clip. Precision: angles with 6 decimals of a degree (< 2e-8 rad) and
positions with enough decimals for 1e-8 m in the chosen unit, so load -> save -> load agrees far
below 1e-6 rad / 1e-6 m.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..atomic import atomic_write_text
from ..errors import InvariantError
from ..skeleton import Motion, Skeleton
from ..units import basis_to_zup, conjugate_quats
from .bvh_read import POSITION_CHANNELS, VALID_CHANNELS

DEFAULT_ROTATION_ORDER = "ZXY"
POSITION_RESOLUTION_M = 1e-8
ANGLE_DECIMALS = 6


def _check_order(order: str, joint: str) -> str:
    order = order.upper()
    if len(order) != 3 or sorted(order) != ["X", "Y", "Z"]:
        raise InvariantError(f"rotation order of {joint!r}", "a permutation of XYZ such as ZXY", repr(order))
    return order


def default_channels(
    skeleton: Skeleton, motion: Motion, rotation_order: str | Mapping[str, str] = DEFAULT_ROTATION_ORDER
) -> tuple[tuple[str, ...], ...]:
    """Root: 3 positions + 3 rotations; others: 3 rotations, plus positions where the motion
    moves the joint's offset (non-root `local_translations`); End Sites: none."""
    moving = np.zeros(skeleton.num_joints, bool)
    if motion.local_translations is not None:
        moving = np.any(np.abs(motion.local_translations - skeleton.offsets) > 1e-12, axis=(0, 2))
    layout: list[tuple[str, ...]] = []
    for j, name in enumerate(skeleton.names):
        if skeleton.end_site[j]:
            layout.append(())
            continue
        order = rotation_order if isinstance(rotation_order, str) else rotation_order.get(name, DEFAULT_ROTATION_ORDER)
        rot = tuple(f"{axis}rotation" for axis in _check_order(order, name))
        layout.append((POSITION_CHANNELS + rot) if j == 0 or moving[j] else rot)
    return tuple(layout)


def _check_layout(skeleton: Skeleton, channels: Sequence[Sequence[str]]) -> tuple[tuple[str, ...], ...]:
    layout = tuple(tuple(c) for c in channels)
    if len(layout) != skeleton.num_joints:
        raise InvariantError("channels", f"one channel list per joint ({skeleton.num_joints})", f"{len(layout)} lists")
    for name, chans, is_end in zip(skeleton.names, layout, skeleton.end_site):
        unknown = [c for c in chans if c not in VALID_CHANNELS]
        if unknown:
            raise InvariantError(f"channels of {name!r}", f"names among {', '.join(VALID_CHANNELS)}", str(unknown))
        if len(set(chans)) != len(chans) or (is_end and chans):
            raise InvariantError(f"channels of {name!r}", "distinct channels, none on End Sites", str(list(chans)))
    return layout


def _euler_degrees(rot: Rotation, axes: str) -> np.ndarray:
    """(N, len(axes)) intrinsic Euler angles [deg], unwrapped along N; exact when the rotation
    lies in the span of `axes` (fewer than 3 channels), as it does for clips read from BVH."""
    full = axes + "".join(a for a in "XYZ" if a not in axes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: still the same rotation
        angles = rot.as_euler(full)[:, : len(axes)]
    return np.degrees(np.unwrap(angles, axis=0))


def _hierarchy(skeleton: Skeleton, layout, offsets_file: np.ndarray, digits: int) -> tuple[list[str], list[int]]:
    lines, order = ["HIERARCHY"], []

    def offset(j: int) -> str:
        return "OFFSET " + " ".join(f"{v:.{digits}f}" for v in offsets_file[j])

    def write(j: int, depth: int) -> None:
        pad = "\t" * depth
        name = skeleton.names[j]
        if skeleton.end_site[j]:
            if depth == 0 or skeleton.children(j):
                raise InvariantError(f"End Site {name!r}", "a leaf below the root", f"children {skeleton.children(j)}")
            lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}\t{offset(j)}", f"{pad}}}"])
            return
        if not name or any(ch.isspace() for ch in name) or name in "{}":
            raise InvariantError("BVH joint name", "a name without whitespace", repr(name))
        order.append(j)
        keyword = "ROOT" if depth == 0 else "JOINT"
        lines.extend([f"{pad}{keyword} {name}", f"{pad}{{", f"{pad}\t{offset(j)}"])
        lines.append(f"{pad}\tCHANNELS {len(layout[j])}" + "".join(f" {c}" for c in layout[j]))
        for child in skeleton.children(j):
            write(child, depth + 1)
        lines.append(f"{pad}}}")

    write(0, 0)
    return lines, order


def _columns(motion: Motion, layout, order: list[int], basis: np.ndarray, scale_m: float) -> list[np.ndarray]:
    """Per written joint, its (F, n) channel values [file units, degrees]."""
    trans = motion.offsets_per_frame()
    trans[:, 0] = motion.root_translation
    trans_file = trans @ basis / scale_m  # row vectors: v_file = C^T v
    rotations_file = conjugate_quats(motion.local_rotations, basis.T)
    columns = []
    for j in order:
        chans = layout[j]
        axes = "".join(c[0] for c in chans if c.endswith("rotation"))
        block = np.empty((motion.num_frames, len(chans)))
        if axes:
            euler = _euler_degrees(Rotation.from_quat(rotations_file[:, j], scalar_first=True), axes)
        for k, channel in enumerate(chans):
            if channel in POSITION_CHANNELS:
                block[:, k] = trans_file[:, j, POSITION_CHANNELS.index(channel)]
            else:
                block[:, k] = euler[:, axes.index(channel[0])]
        columns.append(block)
    return columns


def save_bvh(
    path: str | Path,
    skeleton: Skeleton,
    motion: Motion,
    channels: Sequence[Sequence[str]] | None = None,
    scale_m: float = 0.01,
    up: str = "Y",
    rotation_order: str | Mapping[str, str] = DEFAULT_ROTATION_ORDER,
    frame_time: float | None = None,
) -> None:
    """Write `motion` on `skeleton` as a BVH file.

    channels: per joint, the channel names to write (e.g. `BvhClip.channels`, to reproduce a
        source layout); None uses `default_channels` with `rotation_order` (one order for all,
        or a mapping joint name -> order, others getting ZXY).
    scale_m: metres per file unit (0.01 = centimetres). up: the file's up axis, "Y" or "Z".
    frame_time: seconds per frame written; None uses 1 / motion.fps.
    """
    if motion.skeleton.num_joints != skeleton.num_joints:
        raise InvariantError(
            "motion", f"{skeleton.num_joints} joints like the skeleton", str(motion.skeleton.num_joints)
        )
    if not (math.isfinite(scale_m) and scale_m > 0):
        raise InvariantError("scale_m", "a positive number of metres per file unit", repr(scale_m))
    frame_time = 1.0 / motion.fps if frame_time is None else float(frame_time)
    if not (math.isfinite(frame_time) and frame_time > 0):
        raise InvariantError("frame_time", "a positive number of seconds", repr(frame_time))
    basis = basis_to_zup(up.upper())
    layout = (
        default_channels(skeleton, motion, rotation_order) if channels is None else _check_layout(skeleton, channels)
    )
    digits = max(0, math.ceil(-math.log10(POSITION_RESOLUTION_M / scale_m)))
    offsets_file = skeleton.offsets @ basis / scale_m
    lines, order = _hierarchy(skeleton, layout, offsets_file, digits)
    values = np.concatenate(
        _columns(motion, layout, order, basis, scale_m) + [np.empty((motion.num_frames, 0))], axis=1
    )
    if values.shape[1] == 0:
        raise InvariantError("channels", "at least one channel in the clip", "none")
    formats = [f"%.{ANGLE_DECIMALS if c.endswith('rotation') else digits}f" for j in order for c in layout[j]]
    row = " ".join(formats)
    lines += ["MOTION", f"Frames: {motion.num_frames}", f"Frame Time: {frame_time!r}"]
    lines += [row % tuple(v) for v in values]
    atomic_write_text(Path(path), "\n".join(lines) + "\n")
