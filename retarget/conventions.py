"""Frames, units and rotation conventions used everywhere inside the package.

Glossary
--------
- World frame: right-handed, **Z up**, metres. Ground is z = 0 in MuJoCo models; a source clip's
  ground height is estimated, never assumed.
- Angles: radians. Quaternions: **(w, x, y, z)**, unit norm, any number of leading batch
  dimensions. scipy's `Rotation` is used with ``scalar_first=True``.
- Local rotation of a joint: rotation of the child frame relative to its parent frame, so that
  ``R_world_child = R_world_parent @ R_parent_child``.
- `T_a_b`: transform of frame b expressed in frame a.
- Conversion between file conventions (BVH Y-up centimetres, degrees, Euler orders) happens only
  in `retarget.io`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

#: Rotation taking Y-up coordinates to Z-up coordinates (+90 deg about X): (x, y, z) -> (x, -z, y).
R_ZUP_FROM_YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
R_YUP_FROM_ZUP = R_ZUP_FROM_YUP.T

IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 4) (w,x,y,z) -> (..., 3, 3) rotation matrices."""
    quat = np.asarray(quat, dtype=float)
    flat = Rotation.from_quat(quat.reshape(-1, 4), scalar_first=True).as_matrix()
    return flat.reshape(quat.shape[:-1] + (3, 3))


def matrix_to_quat(mat: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 4) (w,x,y,z), with w >= 0."""
    mat = np.asarray(mat, dtype=float)
    flat = Rotation.from_matrix(mat.reshape(-1, 3, 3)).as_quat(canonical=True, scalar_first=True)
    return flat.reshape(mat.shape[:-2] + (4,))


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (..., 4) (w,x,y,z) quaternions (broadcasting)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    ra = Rotation.from_quat(a.reshape(-1, 4), scalar_first=True)
    rb = Rotation.from_quat(b.reshape(-1, 4), scalar_first=True)
    return (ra * rb).as_quat(scalar_first=True).reshape(a.shape)


def quat_angle(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Angle [rad] in [0, pi] of the rotation between (..., 4) quaternions a and b, or of the
    rotation `a` itself when `b` is None: 2 acos(|a . b| / (|a| |b|)). Neither needs unit
    length; a zero quaternion counts as a half turn (never NaN).

    The one numpy form of the quaternion angle; the compiled kernels use `ik.rotmath.quat_angle`.
    """
    a = np.asarray(a, float)
    if b is None:
        dot = np.abs(a[..., 0])
        norm = np.linalg.norm(a, axis=-1)
    else:
        a, b = np.broadcast_arrays(a, np.asarray(b, float))
        dot = np.abs(np.sum(a * b, axis=-1))
        norm = np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1)
    return 2.0 * np.arccos(np.clip(dot / np.maximum(norm, 1e-12), 0.0, 1.0))
