"""Allocation-free 3D rotation primitives for the compiled CCD kernels.

Every routine writes into an `out` array supplied by the caller so that the inner loops never
allocate. Quaternions are (w, x, y, z); matrices are 3x3 row-major with `R @ v` rotating v.
Nothing here can produce NaN from finite input: no acos/asin, no division by a length that was
not checked first.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import no_refcount

#: Lengths / sines below this count as zero (vectors are in metres or unit vectors).
TINY = 1e-12


@no_refcount
def axis_angle_matrix(axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """Rotation by `angle` [rad] about the unit `axis` (3,) into out (3, 3) (Rodrigues)."""
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    x, y, z = axis[0], axis[1], axis[2]
    out[0, 0] = t * x * x + c
    out[0, 1] = t * x * y - s * z
    out[0, 2] = t * x * z + s * y
    out[1, 0] = t * x * y + s * z
    out[1, 1] = t * y * y + c
    out[1, 2] = t * y * z - s * x
    out[2, 0] = t * x * z - s * y
    out[2, 1] = t * y * z + s * x
    out[2, 2] = t * z * z + c


@no_refcount
def axis_angle_matrix_xyz(x: float, y: float, z: float, angle: float, out: np.ndarray) -> None:
    """`axis_angle_matrix` with the axis as three scalars (no row view: that costs reference
    counting in the forward-kinematics loop)."""
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    out[0, 0] = t * x * x + c
    out[0, 1] = t * x * y - s * z
    out[0, 2] = t * x * z + s * y
    out[1, 0] = t * x * y + s * z
    out[1, 1] = t * y * y + c
    out[1, 2] = t * y * z - s * x
    out[2, 0] = t * x * z - s * y
    out[2, 1] = t * y * z + s * x
    out[2, 2] = t * z * z + c


@no_refcount
def matmul3(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a @ b for 3x3 matrices (out must not alias a or b)."""
    for i in range(3):
        for k in range(3):
            out[i, k] = a[i, 0] * b[0, k] + a[i, 1] * b[1, k] + a[i, 2] * b[2, k]


@no_refcount
def matmul3_tn(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a.T @ b for 3x3 matrices."""
    for i in range(3):
        for k in range(3):
            out[i, k] = a[0, i] * b[0, k] + a[1, i] * b[1, k] + a[2, i] * b[2, k]


@no_refcount
def matmul3_nt(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a @ b.T for 3x3 matrices."""
    for i in range(3):
        for k in range(3):
            out[i, k] = a[i, 0] * b[k, 0] + a[i, 1] * b[k, 1] + a[i, 2] * b[k, 2]


@no_refcount
def rotate_vec(rot: np.ndarray, vec: np.ndarray) -> None:
    """vec <- rot @ vec, in place."""
    x, y, z = vec[0], vec[1], vec[2]
    for i in range(3):
        vec[i] = rot[i, 0] * x + rot[i, 1] * y + rot[i, 2] * z


@no_refcount
def rotate_mat(rot: np.ndarray, mat: np.ndarray) -> None:
    """mat <- rot @ mat, in place."""
    for k in range(3):
        x, y, z = mat[0, k], mat[1, k], mat[2, k]
        for i in range(3):
            mat[i, k] = rot[i, 0] * x + rot[i, 1] * y + rot[i, 2] * z


@no_refcount
def quat_to_matrix(q: np.ndarray, out: np.ndarray) -> None:
    """Matrix of quaternion q (4,), normalised on the fly; identity for a zero quaternion."""
    n = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    if n < TINY:
        for i in range(3):
            for k in range(3):
                out[i, k] = 1.0 if i == k else 0.0
        return
    s = 2.0 / n
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - s * (y * y + z * z)
    out[0, 1] = s * (x * y - w * z)
    out[0, 2] = s * (x * z + w * y)
    out[1, 0] = s * (x * y + w * z)
    out[1, 1] = 1.0 - s * (x * x + z * z)
    out[1, 2] = s * (y * z - w * x)
    out[2, 0] = s * (x * z - w * y)
    out[2, 1] = s * (y * z + w * x)
    out[2, 2] = 1.0 - s * (x * x + y * y)


@no_refcount
def quat_to_matrix_at(qs: np.ndarray, a: int, out: np.ndarray) -> None:
    """`quat_to_matrix` of the quaternion qs[a:a + 4] (no slice view)."""
    w, x, y, z = qs[a], qs[a + 1], qs[a + 2], qs[a + 3]
    n = w * w + x * x + y * y + z * z
    if n < TINY:
        for i in range(3):
            for k in range(3):
                out[i, k] = 1.0 if i == k else 0.0
        return
    s = 2.0 / n
    out[0, 0] = 1.0 - s * (y * y + z * z)
    out[0, 1] = s * (x * y - w * z)
    out[0, 2] = s * (x * z + w * y)
    out[1, 0] = s * (x * y + w * z)
    out[1, 1] = 1.0 - s * (x * x + z * z)
    out[1, 2] = s * (y * z - w * x)
    out[2, 0] = s * (x * z - w * y)
    out[2, 1] = s * (y * z + w * x)
    out[2, 2] = 1.0 - s * (x * x + y * y)


@njit(cache=True, inline="always")
def _shepperd(m00, m01, m02, m10, m11, m12, m20, m21, m22):
    """Unnormalised (w, x, y, z) of a rotation matrix (Shepperd's method), as `matrix_to_quat`."""
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    if m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, TINY))
        return (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    if m11 > m22:
        s = 2.0 * math.sqrt(max(1.0 + m11 - m00 - m22, TINY))
        return (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    s = 2.0 * math.sqrt(max(1.0 + m22 - m00 - m11, TINY))
    return (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s


@no_refcount
def matrix_to_quat_at(mats: np.ndarray, b: int, out: np.ndarray, o: int) -> None:
    """`matrix_to_quat` of mats[b] (3, 3) into out[o:o + 4] (no views)."""
    w, x, y, z = _shepperd(
        mats[b, 0, 0],
        mats[b, 0, 1],
        mats[b, 0, 2],
        mats[b, 1, 0],
        mats[b, 1, 1],
        mats[b, 1, 2],
        mats[b, 2, 0],
        mats[b, 2, 1],
        mats[b, 2, 2],
    )
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    out[o] = sign * w / n
    out[o + 1] = sign * x / n
    out[o + 2] = sign * y / n
    out[o + 3] = sign * z / n


@no_refcount
def matrix_angle(m: np.ndarray) -> float:
    """Rotation angle [rad] of matrix m: `quat_angle` of `matrix_to_quat`, with no quaternion array."""
    w, x, y, z = _shepperd(m[0, 0], m[0, 1], m[0, 2], m[1, 0], m[1, 1], m[1, 2], m[2, 0], m[2, 1], m[2, 2])
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    qx, qy, qz = sign * x / n, sign * y / n, sign * z / n
    v = math.sqrt(qx * qx + qy * qy + qz * qz)
    return 2.0 * math.atan2(v, abs(sign * w / n))


@no_refcount
def matrix_to_quat(m: np.ndarray, out: np.ndarray) -> None:
    """Unit quaternion (w >= 0) of rotation matrix m (Shepperd's method, no sqrt of negatives)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w = 0.25 * s
        x = (m[2, 1] - m[1, 2]) / s
        y = (m[0, 2] - m[2, 0]) / s
        z = (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[0, 0] - m[1, 1] - m[2, 2], TINY))
        w = (m[2, 1] - m[1, 2]) / s
        x = 0.25 * s
        y = (m[0, 1] + m[1, 0]) / s
        z = (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + m[1, 1] - m[0, 0] - m[2, 2], TINY))
        w = (m[0, 2] - m[2, 0]) / s
        x = (m[0, 1] + m[1, 0]) / s
        y = 0.25 * s
        z = (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + m[2, 2] - m[0, 0] - m[1, 1], TINY))
        w = (m[1, 0] - m[0, 1]) / s
        x = (m[0, 2] + m[2, 0]) / s
        y = (m[1, 2] + m[2, 1]) / s
        z = 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    out[0] = sign * w / n
    out[1] = sign * x / n
    out[2] = sign * y / n
    out[3] = sign * z / n


@no_refcount
def quat_mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Hamilton product out = a * b (out must not alias a or b)."""
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]


@no_refcount
def quat_mul_conj(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a * conj(b), i.e. a * b^-1 for unit quaternions (w, x, y, z)."""
    w0, x0, y0, z0 = a[0], a[1], a[2], a[3]
    w1, x1, y1, z1 = b[0], -b[1], -b[2], -b[3]
    out[0] = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1
    out[1] = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1
    out[2] = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1
    out[3] = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1


@no_refcount
def quat_normalize(q: np.ndarray) -> None:
    """Normalise q in place; a zero quaternion becomes the identity."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n < TINY:
        q[0], q[1], q[2], q[3] = 1.0, 0.0, 0.0, 0.0
        return
    for i in range(4):
        q[i] /= n


@no_refcount
def rotvec_to_quat(rotvec: np.ndarray, out: np.ndarray) -> None:
    """Unit quaternion of a rotation vector [rad]."""
    angle = math.sqrt(rotvec[0] ** 2 + rotvec[1] ** 2 + rotvec[2] ** 2)
    out[0] = math.cos(0.5 * angle)
    if angle < TINY:
        for i in range(3):
            out[i + 1] = 0.5 * rotvec[i]
        quat_normalize(out)
        return
    s = math.sin(0.5 * angle) / angle
    for i in range(3):
        out[i + 1] = s * rotvec[i]


@no_refcount
def quat_angle(q: np.ndarray) -> float:
    """Rotation angle [rad] in [0, pi] of a (not necessarily unit) quaternion."""
    v = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return 2.0 * math.atan2(v, abs(q[0]))


@no_refcount
def matrix_to_rotvec(m: np.ndarray, out: np.ndarray) -> None:
    """Rotation vector [rad] (angle in [0, pi]) of rotation matrix m."""
    w, x, y, z = _shepperd(m[0, 0], m[0, 1], m[0, 2], m[1, 0], m[1, 1], m[1, 2], m[2, 0], m[2, 1], m[2, 2])
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    q0, q1, q2, q3 = sign * w / n, sign * x / n, sign * y / n, sign * z / n  # `matrix_to_quat`
    v = math.sqrt(q1 * q1 + q2 * q2 + q3 * q3)
    if v < TINY:
        out[0], out[1], out[2] = 2.0 * q1, 2.0 * q2, 2.0 * q3
        return
    angle = 2.0 * math.atan2(v, q0)
    out[0], out[1], out[2] = q1 / v * angle, q2 / v * angle, q3 / v * angle


@no_refcount
def corrective_rotation(u: np.ndarray, v: np.ndarray, out: np.ndarray) -> bool:
    """Rotation vector turning direction u onto direction v (paper Eq. 1), robustly.

    The angle is atan2(|u x v|, u . v), never acos; the cross product is normalised only when
    it is not (near) zero. Zero-length u or v, or parallel vectors, give a zero rotation; exactly
    opposite vectors give pi about a deterministic perpendicular axis. Returns False when no
    rotation is defined (zero-length input).
    """
    nu = math.sqrt(u[0] ** 2 + u[1] ** 2 + u[2] ** 2)
    nv = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    if nu < TINY or nv < TINY:
        return False
    cx = u[1] * v[2] - u[2] * v[1]
    cy = u[2] * v[0] - u[0] * v[2]
    cz = u[0] * v[1] - u[1] * v[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    angle = math.atan2(s, d)
    if s > TINY * nu * nv:
        out[0] = cx / s * angle
        out[1] = cy / s * angle
        out[2] = cz / s * angle
        return True
    if d > 0.0:
        return True
    # Opposite directions: any perpendicular axis works; take the one least aligned with u.
    ax, ay, az = abs(u[0]), abs(u[1]), abs(u[2])
    if ax <= ay and ax <= az:
        px, py, pz = 0.0, -u[2], u[1]
    elif ay <= az:
        px, py, pz = u[2], 0.0, -u[0]
    else:
        px, py, pz = -u[1], u[0], 0.0
    n = math.sqrt(px * px + py * py + pz * pz)
    out[0] = px / n * math.pi
    out[1] = py / n * math.pi
    out[2] = pz / n * math.pi
    return True
