"""Joint limits for the CCD updates: hinge clamping and swing-twist limits for ball joints.

Hinges and slides are clamped to their range at every update. For a hinge the corrective angle
is chosen on the circle: the objective of a single hinge update is a sinusoid in the angle, so
when the unconstrained optimum lies outside the range the best admissible angle is the range end
nearer to it *around the circle* (not on the line), and a 2*pi alias inside the range is used
when one exists.

Ball joints (paper section 14, Appendix A): MuJoCo gives a ball joint one number, `range[1]`,
the largest rotation angle from the reference orientation. We decompose the local rotation into
a twist about the bone axis and a swing of the bone axis (q = q_swing * q_twist), clamp the swing
to a cone of half-angle `swing_max` and the twist to `+-twist_max`, recompose, and finally cap the
total rotation angle at `range[1]` so that the result is always inside MuJoCo's own limit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import no_refcount
from .rotmath import TINY, quat_angle, quat_mul, quat_mul_conj

TWO_PI = 2.0 * math.pi


@no_refcount
def wrap_angle(angle: float) -> float:
    """Angle [rad] wrapped into (-pi, pi]."""
    a = angle - TWO_PI * math.floor((angle + math.pi) / TWO_PI)
    if a <= -math.pi:
        a += TWO_PI
    return a


@no_refcount
def best_hinge_step(phi_star: float, lo_step: float, hi_step: float) -> float:
    """Admissible hinge step [rad] in [lo_step, hi_step] closest around the circle to phi_star.

    lo_step/hi_step are the range ends relative to the current angle (lo_step <= 0 <= hi_step
    for a joint inside its range). Among phi_star + 2*pi*k the smallest admissible one wins;
    otherwise the range end with the larger cos(step - phi_star).
    """
    phi = wrap_angle(phi_star)
    best = 0.0
    found = False
    for k in range(-1, 2):
        cand = phi + TWO_PI * k
        if lo_step <= cand <= hi_step:
            if not found or abs(cand) < abs(best):
                best = cand
                found = True
    if found:
        return best
    if math.cos(lo_step - phi) >= math.cos(hi_step - phi):
        return lo_step
    return hi_step


@no_refcount
def clamp(x: float, lo: float, hi: float) -> float:
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@no_refcount
def swing_twist(q: np.ndarray, twist_axis: np.ndarray, swing: np.ndarray, twist: np.ndarray) -> None:
    """Decompose unit q = swing * twist with twist about the unit `twist_axis` (Appendix A).

    With the axis along z this is Eq. (14)-(15): twist = (w, 0, 0, z)/sqrt(w^2 + z^2). When
    w^2 + (v.axis)^2 vanishes (a half-turn swing) the twist is undefined and taken as identity.
    """
    proj = q[1] * twist_axis[0] + q[2] * twist_axis[1] + q[3] * twist_axis[2]
    n = math.sqrt(q[0] * q[0] + proj * proj)
    if n < TINY:
        twist[0], twist[1], twist[2], twist[3] = 1.0, 0.0, 0.0, 0.0
    else:
        twist[0] = q[0] / n
        twist[1] = proj * twist_axis[0] / n
        twist[2] = proj * twist_axis[1] / n
        twist[3] = proj * twist_axis[2] / n
    quat_mul_conj(q, twist, swing)


@no_refcount
def cap_angle(q: np.ndarray, max_angle: float) -> None:
    """Shrink unit q in place (same axis) so that its rotation angle is at most max_angle [rad]."""
    if q[0] < 0.0:
        for i in range(4):
            q[i] = -q[i]
    angle = quat_angle(q)
    if angle <= max_angle:
        return
    v = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if v < TINY:
        return
    half = 0.5 * max(max_angle, 0.0)
    s = math.sin(half) / v
    q[0] = math.cos(half)
    q[1] *= s
    q[2] *= s
    q[3] *= s


@njit(cache=True)
def clamp_ball(q: np.ndarray, twist_axis: np.ndarray, swing_max: float, twist_max: float, total_max: float) -> None:
    """Clamp unit quaternion q in place: swing cone, twist range, then total angle (MuJoCo)."""
    clamp_ball_into(q, twist_axis, swing_max, twist_max, total_max, np.empty(4), np.empty(4))


@no_refcount
def clamp_ball_into(
    q: np.ndarray,
    twist_axis: np.ndarray,
    swing_max: float,
    twist_max: float,
    total_max: float,
    swing: np.ndarray,
    twist: np.ndarray,
) -> None:
    """`clamp_ball` with its scratch (swing, twist (4,)) from the caller."""
    swing_twist(q, twist_axis, swing, twist)
    cap_angle(swing, swing_max)
    # The twist's sign is carried by the projection onto the axis; cap_angle keeps the axis.
    cap_angle(twist, twist_max)
    quat_mul(swing, twist, q)
    cap_angle(q, total_max)
