"""A joint trajectory resampled to another frame rate: linear for scalars, slerp for rotations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..errors import RetargetError
from ..mjcf import BALL, FREE, KinematicTree


def resample_qpos(tree: KinematicTree, qpos: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """qpos (F, nq) at `fps_in` [1/s] resampled to (F', nq) at `fps_out` over the same span.

    Frame k' sits at time k' / fps_out; the last one at or before the input's last frame.
    Hinge and slide coordinates and the free joint's position interpolate linearly; free and
    ball quaternions (w, x, y, z) by slerp.
    """
    if not (np.isfinite(fps_out) and fps_out > 0):
        raise RetargetError(f"--fps must be a positive frame rate, got {fps_out!r}")
    qpos = np.asarray(qpos, float)
    frames = qpos.shape[0]
    t_in = np.arange(frames) / fps_in
    count = int(np.floor(t_in[-1] * fps_out + 1e-9)) + 1
    t_out = np.arange(count) / fps_out
    if frames == 1:
        return np.repeat(qpos, count, axis=0)
    out = np.empty((count, qpos.shape[1]))
    for column in range(qpos.shape[1]):
        out[:, column] = np.interp(t_out, t_in, qpos[:, column])
    for j, jtype in enumerate(tree.jnt_type):
        adr = int(tree.jnt_qposadr[j])
        if jtype == FREE:
            adr += 3
        elif jtype != BALL:
            continue
        rotations = Rotation.from_quat(qpos[:, adr : adr + 4], scalar_first=True)
        out[:, adr : adr + 4] = Slerp(t_in, rotations)(t_out).as_quat(scalar_first=True)
    return out
