"""BVH clips in and out, converted at this boundary to Z-up, metres, radians, (w, x, y, z).

File conventions handled here:
- Rotation channels compose in file order as intrinsic rotations (the parent-frame order of a
  BVH's "Zrotation Xrotation Yrotation" is R = Rz @ Rx @ Ry), in degrees.
- A six-number OFFSET (SOMA) adds the joint's rest rotation: local rotation = rest @ channels.
- Position channels REPLACE the joint's OFFSET components they name (verified against another
  library's ground truth, see ../shared/mocap/SOURCES.md). Root positions become
  `Motion.root_translation`; non-root ones `Motion.local_translations`.
- The file's up axis (Y by BVH convention) is turned into Z-up by a change of basis C:
  offsets v' = C v and rotations R' = C R C^T.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InvariantError
from ..skeleton import Motion, Skeleton
from ..units import basis_to_zup, conjugate_quats, detect_unit, detect_up_axis, height_along, reference_poses
from .bvh_read import POSITION_CHANNELS, RawBvh, read_bvh_raw
from .bvh_write import save_bvh

__all__ = ["BvhClip", "load_bvh", "save_bvh", "save_bvh_clip"]


@dataclass(frozen=True)
class BvhClip:
    """A BVH file converted to the package's conventions, with what is needed to write it back.

    skeleton / motion: Z-up, metres, radians, (w, x, y, z).
    channels: per joint, the BVH channel names in file order (empty for End Sites).
    scale_m: metres per file length unit that was applied.
    units: how `scale_m` was chosen, e.g. "cm", "m", "cmu (0.056444 m)", or "given".
    up_axis: the file's up axis, "Y" or "Z".
    path: the file read.
    frame_time_s: seconds per frame as written in the file.
    """

    skeleton: Skeleton
    motion: Motion
    channels: tuple[tuple[str, ...], ...]
    scale_m: float
    units: str
    up_axis: str
    path: str
    frame_time_s: float

    @property
    def num_end_sites(self) -> int:
        return int(np.count_nonzero(self.skeleton.end_site))


def intrinsic_euler_quats(order: str, degrees: np.ndarray) -> np.ndarray:
    """(N, 4) (x, y, z, w) quaternions of intrinsic rotations by `degrees` (N, len(order)) about
    the axes of `order` ("ZXY": Rz @ Rx @ Ry): the figures of scipy's
    `Rotation.from_euler(order, degrees, degrees=True).as_quat()`, sooner.

    Each axis's quaternion is scipy's own (`from_euler` of that axis alone); their product is
    taken as `from_euler` takes it (each factor has one axis, so every product is exact to the
    same last bit), on whole arrays instead of one rotation at a time.
    """
    quat = Rotation.from_euler(order[0], degrees[:, :1], degrees=True).as_quat()
    for k in range(1, len(order)):
        axis = Rotation.from_euler(order[k], degrees[:, k : k + 1], degrees=True).as_quat()
        px, py, pz, pw = quat.T
        qx, qy, qz, qw = axis.T
        quat = np.stack(
            [
                pw * qx + qw * px + (py * qz - pz * qy),
                pw * qy + qw * py + (pz * qx - px * qz),
                pw * qz + qw * pz + (px * qy - py * qx),
                pw * qw - px * qx - py * qy - pz * qz,
            ],
            axis=1,
        )
    return quat


def _joint_rotations(raw: RawBvh) -> np.ndarray:
    """(F, J, 4) local rotations in the file's frame, grouped by Euler order for speed."""
    frames, joints = raw.values.shape[0], len(raw.names)
    quats = np.zeros((frames, joints, 4))
    quats[..., 0] = 1.0
    groups: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, (chans, start) in enumerate(zip(raw.channels, raw.column_starts())):
        rot = [(c[0], start + k) for k, c in enumerate(chans) if c.endswith("rotation")]
        if rot:
            order = "".join(axis for axis, _ in rot)
            group = groups.setdefault(order, ([], []))
            group[0].append(j)
            group[1].append([col for _, col in rot])
    for order, (joint_ids, cols) in groups.items():
        angles = raw.values[:, np.array(cols)]  # (F, Jg, k) degrees
        flat = intrinsic_euler_quats(order, angles.reshape(-1, len(order)))  # (x, y, z, w)
        quats[:, joint_ids] = np.roll(flat, 1, axis=-1).reshape(frames, len(joint_ids), 4)
    if raw.rest_rotations is not None:
        # Six-number OFFSETs (SOMA): the channels turn the joint from its rest orientation.
        for j, chans in enumerate(raw.channels):
            order = "".join(c[0] for c in chans if c.endswith("rotation")) or "XYZ"
            if raw.end_site[j] or not np.any(raw.rest_rotations[j]):
                continue
            rest = Rotation.from_euler(order, raw.rest_rotations[j], degrees=True)
            quats[:, j] = (rest * Rotation.from_quat(quats[:, j], scalar_first=True)).as_quat(scalar_first=True)
    return quats


def _joint_translations(raw: RawBvh) -> np.ndarray:
    """(F, J, 3) local translations [file units]: OFFSETs with position channels substituted."""
    trans = np.broadcast_to(raw.offsets, (raw.values.shape[0],) + raw.offsets.shape).copy()
    for j, (chans, start) in enumerate(zip(raw.channels, raw.column_starts())):
        for k, channel in enumerate(chans):
            if channel in POSITION_CHANNELS:
                trans[:, j, POSITION_CHANNELS.index(channel)] = raw.values[:, start + k]
    return trans


def _file_frame_motion(raw: RawBvh) -> Motion:
    """The clip as a Motion in the file's own axes and units (detection runs on it)."""
    skeleton = Skeleton(raw.names, np.array(raw.parents), raw.offsets, np.array(raw.end_site))
    trans = _joint_translations(raw)
    moving = any(c in POSITION_CHANNELS for chans in raw.channels[1:] for c in chans)
    local = None
    if moving:
        # The root's position channels are its world position (root_translation); its entry in
        # the per-frame offsets is its OFFSET, as in a file whose other joints have no positions.
        local = trans.copy()
        local[:, 0] = raw.offsets[0]
    return Motion(skeleton, 1.0 / raw.frame_time_s, trans[:, 0].copy(), _joint_rotations(raw), local)


def _convert(file_motion: Motion, scale_m: float, up: str) -> Motion:
    basis = basis_to_zup(up)
    skel = file_motion.skeleton
    skeleton = Skeleton(skel.names, skel.parents, scale_m * skel.offsets @ basis.T, skel.end_site)
    rot_zup = conjugate_quats(file_motion.local_rotations, basis)
    local = file_motion.local_translations
    return Motion(
        skeleton,
        file_motion.fps,
        scale_m * file_motion.root_translation @ basis.T,
        rot_zup,
        None if local is None else scale_m * local @ basis.T,
    )


def load_bvh(path: str | Path, scale: float | None = None, up: str | None = None) -> BvhClip:
    """Read a BVH file into the package's conventions.

    scale: metres per file unit; None detects it from the standing height (see retarget.units).
    up: the file's up axis, "Y" or "Z"; None detects it (Y unless clearly Z).
    Raises `BvhParseError` (file and line) on malformed input.
    """
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise InvariantError("scale", "a positive number of metres per file unit", repr(scale))
    if up is not None:
        up = up.upper()
        basis_to_zup(up)
    raw = read_bvh_raw(path)
    file_motion = _file_frame_motion(raw)
    if up is None or scale is None:
        poses = reference_poses(file_motion)
        up = up or detect_up_axis(poses)
    if scale is None:
        unit = detect_unit(height_along(poses, up))
        scale, units = unit.scale_m, unit.label
    else:
        units = "given"
    motion = _convert(file_motion, float(scale), up)
    return BvhClip(
        skeleton=motion.skeleton,
        motion=motion,
        channels=raw.channels,
        scale_m=float(scale),
        units=units,
        up_axis=up,
        path=str(path),
        frame_time_s=raw.frame_time_s,
    )


def save_bvh_clip(path: str | Path, clip: BvhClip, scale_m: float | None = None, up: str | None = None) -> None:
    """Write `clip` back in its own channel layout, units and up axis (unless overridden)."""
    save_bvh(
        path,
        clip.skeleton,
        clip.motion,
        channels=clip.channels,
        scale_m=clip.scale_m if scale_m is None else scale_m,
        up=clip.up_axis if up is None else up,
        frame_time=clip.frame_time_s,
    )
