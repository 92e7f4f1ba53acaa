"""CCD joint updates and one pass over a priority level (paper sections 4-9, 12-14).

A joint update gathers, for every active effector of the level that the joint may move, the
pair (effector - anchor, target - anchor) -- and, for effectors with an orientation weight, the
pairs of their frame axes -- and turns the joint by the corrective rotation:

- hinge: the exact weighted optimum about the joint axis, atan2(sum w a.(u_p x v_p),
  sum w u_p.v_p) with u_p, v_p projected onto the plane perpendicular to the axis (Eq. 1 with
  the axis projected onto the joint axis); shared joints thus weight all their goals (9.2);
- ball: the weighted mean of the per-pair Eq. (1) rotation vectors, then swing-twist clamped;
- slide: the weighted mean displacement along the axis.

The angle is then scaled by the bias factor with error feedback (8), clamped to the maximum
step, and clamped to the joint range (7). With ordered priorities (9.1) a lower level's update
is halved until no higher-priority effector ends farther than max(its tolerance, its current
error) from its target, and dropped if that fails. Only the effectors (and, when needed, the
joint axes) that the joint moves are rotated; no forward kinematics runs inside a pass.

Performance note: `sweep`, `run_level` and `ball_step` allocate nothing (their scratch is the
state's) and are compiled without numba's reference counting (see `kernel`); the hot loop
takes plain arrays, indexes scalars and keeps the hinge update inline.
"""

from __future__ import annotations

import math

from numba import njit

from ..mjcf import BALL, HINGE, SLIDE
from .jit import no_refcount
from .limits import best_hinge_step, clamp, clamp_ball_into
from .rotmath import (
    TINY,
    axis_angle_matrix,
    corrective_rotation,
    matmul3,
    matmul3_nt,
    matrix_to_quat,
    quat_angle,
    quat_mul,
    quat_mul_conj,
    quat_normalize,
    quat_to_matrix,
    rotvec_to_quat,
)

_BALL, _HINGE, _SLIDE = BALL, HINGE, SLIDE
BOUNCE_NONE, BOUNCE_BOUNCE, BOUNCE_SMART = 0, 1, 2
GUARD_TRIES = 4


@no_refcount
def gain_factor(bias, feedback_m, lo, hi, err):
    """Bias factor with error feedback, clamped (paper 8): 1 + (bias - 1) min(1, err / feedback)."""
    return clamp(1.0 + (bias - 1.0) * min(1.0, err / feedback_m), lo, hi)


@no_refcount
def orientation_error(re, rt, e, rel, q4):
    """Angle [rad] between effector frame re[e] and target rt[e]."""
    for i in range(3):
        for k in range(3):
            rel[i, k] = rt[e, i, 0] * re[e, k, 0] + rt[e, i, 1] * re[e, k, 1] + rt[e, i, 2] * re[e, k, 2]
    matrix_to_quat(rel, q4)
    return quat_angle(q4)


@no_refcount
def ball_step(
    j, side, omega, q, j_qadr, j_limited, j_twist_axis, j_swing_max, j_twist_max, j_total_max, jframe, rot, qn, vec, mat
):
    """Ball joint: world rotation vector omega of the moved set -> clamped local quaternion qn and the
    world rotation rot that the moved set actually undergoes; returns its angle [rad].
    vec (>= 12, 4), mat (>= 4, 3, 3): scratch (rows 7-11 and 2-3 are used here)."""
    qa = j_qadr[j]
    qcur = vec[7]
    for i in range(4):
        qcur[i] = q[qa + i]
    quat_normalize(qcur)
    frame = jframe[j]
    rv = vec[8]
    for i in range(3):
        # The joint's pre-frame sees the world rotation as frame^T omega; root side inverts it.
        rv[i] = side * (frame[0, i] * omega[0] + frame[1, i] * omega[1] + frame[2, i] * omega[2])
    dq = vec[9]
    rotvec_to_quat(rv, dq)
    quat_mul(dq, qcur, qn)
    quat_normalize(qn)
    if j_limited[j]:
        clamp_ball_into(qn, j_twist_axis[j], j_swing_max[j], j_twist_max[j], j_total_max[j], vec[10], vec[11])
    quat_mul_conj(qn, qcur, dq)
    d = mat[2]
    quat_to_matrix(dq, d)
    tmp = mat[3]
    if side > 0:
        matmul3(frame, d, tmp)  # child side turns by frame D frame^T
    else:
        matmul3_nt(frame, d, tmp)  # root side turns the other way: frame D^T frame^T
    matmul3_nt(tmp, frame, rot)
    return quat_angle(dq)


@njit(cache=True, inline="always")
def rotation_keeps_higher_levels(level, j, rot, px, py, pz, act, e_level, moves, pe, pt, e_tol, err):
    """The guard of ordered priorities: turning joint j's moved side by `rot` about (px, py, pz)
    leaves every active higher-priority effector it moves within max(its tolerance, its error)."""
    for h in range(e_level.shape[0]):
        if not act[h] or e_level[h] >= level or not moves[j, h]:
            continue
        dx, dy, dz = pe[h, 0] - px, pe[h, 1] - py, pe[h, 2] - pz
        nx = px + rot[0, 0] * dx + rot[0, 1] * dy + rot[0, 2] * dz - pt[h, 0]
        ny = py + rot[1, 0] * dx + rot[1, 1] * dy + rot[1, 2] * dz - pt[h, 1]
        nz = pz + rot[2, 0] * dx + rot[2, 1] * dy + rot[2, 2] * dz - pt[h, 2]
        allowed = max(e_tol[h], err[h]) + 1e-12
        if nx * nx + ny * ny + nz * nz > allowed * allowed:
            return False
    return True


@no_refcount
def reached(e, act, err, oerr, e_tol, e_ow, has_quat, otol):
    """Effector e is inactive or within its position (and, if weighted, orientation) tolerance.

    The solver's one tolerance check outside the hot loop of `run_level` (which keeps it inline:
    even an inlined call costs reference counting of its array arguments there, 1.6x measured).
    Plain arrays, not the model tuple: numba increfs every member of a tuple argument per call."""
    if not act[e]:
        return True
    if err[e] > e_tol[e]:
        return False
    if has_quat and e_ow[e] > 0.0 and oerr[e] > otol:
        return False
    return True


@no_refcount
def run_level(
    level,
    order,
    n,
    mode,
    infl,
    moves,
    side,
    mdof,
    mdof_len,
    e_level,
    e_weight,
    e_ow,
    e_tol,
    j_type,
    j_qadr,
    j_lo,
    j_hi,
    j_comfort,
    j_limited,
    j_twist_axis,
    j_swing_max,
    j_twist_max,
    j_total_max,
    q,
    pe,
    re,
    err,
    oerr,
    janchor,
    jaxis,
    jframe,
    pt,
    rt,
    act,
    has_quat,
    opt,
    guard,
    update_axes,
    vec,
    mat,
):
    """One pass over the `n` joints `order` of priority `level` (tables already sliced per base).

    Bounce modes: NONE visits 0..n-1; BOUNCE visits prefixes of growing length (0; 0,1; 0,1,2;
    ...) so the start end of the order takes most of the motion (Listing 3); SMART returns to
    joint 0 only when a joint moved more than smart_threshold_rad (Listing 4), within 4 n^2
    updates. Every mode stops as soon as the level's effectors are all within tolerance.
    """
    if n == 0:
        return
    ne = e_level.shape[0]
    otol = opt.orientation_tolerance_rad
    # Scratch from the state (`kernel.State`): no allocation, so no reference counting here.
    rot = mat[0]
    rel = mat[1]
    q4 = vec[0]
    qn = vec[1]
    omega = vec[2]
    rv = vec[3]
    u = vec[4]
    v = vec[5]
    shift = vec[6]
    shift[0] = 0.0
    shift[1] = 0.0
    shift[2] = 0.0
    budget = 4 * n * n + 4
    i = 0
    prefix = 0
    count = 0
    while True:
        j = order[i]
        moved = 0.0
        # ---- gather: is the joint serving this level, and its largest error.
        emax = 0.0
        anyeff = False
        for e in range(ne):
            if act[e] and e_level[e] == level and infl[j, e]:
                anyeff = True
                if err[e] > emax:
                    emax = err[e]
        t = j_type[j]
        s = side[j]
        qa = j_qadr[j]
        px, py, pz = janchor[j, 0], janchor[j, 1], janchor[j, 2]
        ax, ay, az = jaxis[j, 0], jaxis[j, 1], jaxis[j, 2]
        apply = False
        if anyeff and not (j_comfort[j] > 0.0 and emax < j_comfort[j]):
            g = gain_factor(opt.bias, opt.bias_feedback_m, opt.bias_min, opt.bias_max, emax)
            shift[0] = 0.0
            shift[1] = 0.0
            shift[2] = 0.0
            if t == _HINGE:
                ss = 0.0
                sc = 0.0
                for e in range(ne):
                    if not (act[e] and e_level[e] == level and infl[j, e]):
                        continue
                    w = e_weight[e]
                    ux, uy, uz = pe[e, 0] - px, pe[e, 1] - py, pe[e, 2] - pz
                    vx, vy, vz = pt[e, 0] - px, pt[e, 1] - py, pt[e, 2] - pz
                    ua = ux * ax + uy * ay + uz * az
                    va = vx * ax + vy * ay + vz * az
                    ux, uy, uz = ux - ua * ax, uy - ua * ay, uz - ua * az
                    vx, vy, vz = vx - va * ax, vy - va * ay, vz - va * az
                    sc += w * (ux * vx + uy * vy + uz * vz)
                    ss += w * (ax * (uy * vz - uz * vy) + ay * (uz * vx - ux * vz) + az * (ux * vy - uy * vx))
                    if has_quat and e_ow[e] > 0.0:
                        wo = w * e_ow[e]
                        for c in range(3):
                            ux, uy, uz = re[e, 0, c], re[e, 1, c], re[e, 2, c]
                            vx, vy, vz = rt[e, 0, c], rt[e, 1, c], rt[e, 2, c]
                            ua = ux * ax + uy * ay + uz * az
                            va = vx * ax + vy * ay + vz * az
                            ux, uy, uz = ux - ua * ax, uy - ua * ay, uz - ua * az
                            vx, vy, vz = vx - va * ax, vy - va * ay, vz - va * az
                            sc += wo * (ux * vx + uy * vy + uz * vz)
                            ss += wo * (ax * (uy * vz - uz * vy) + ay * (uz * vx - ux * vz) + az * (ux * vy - uy * vx))
                if ss * ss + sc * sc > 1e-24:
                    cur = q[qa]
                    if s > 0:
                        plo, phi_hi = j_lo[j] - cur, j_hi[j] - cur
                    else:
                        plo, phi_hi = cur - j_hi[j], cur - j_lo[j]
                    phi = best_hinge_step(math.atan2(ss, sc), plo, phi_hi) * g
                    phi = clamp(phi, -opt.max_step_rad, opt.max_step_rad)
                    phi = clamp(phi, min(plo, 0.0), max(phi_hi, 0.0))
                    u[0], u[1], u[2] = ax, ay, az
                    axis_angle_matrix(u, phi, rot)
                    ok = True
                    if guard:
                        # `rotation_keeps_higher_levels` written out: an inlined call increfs its
                        # eight array arguments on every update.
                        for _ in range(GUARD_TRIES):
                            ok = True
                            for h in range(ne):
                                if not act[h] or e_level[h] >= level or not moves[j, h]:
                                    continue
                                dx, dy, dz = pe[h, 0] - px, pe[h, 1] - py, pe[h, 2] - pz
                                nx = px + rot[0, 0] * dx + rot[0, 1] * dy + rot[0, 2] * dz - pt[h, 0]
                                ny = py + rot[1, 0] * dx + rot[1, 1] * dy + rot[1, 2] * dz - pt[h, 1]
                                nz = pz + rot[2, 0] * dx + rot[2, 1] * dy + rot[2, 2] * dz - pt[h, 2]
                                allowed = max(e_tol[h], err[h]) + 1e-12
                                if nx * nx + ny * ny + nz * nz > allowed * allowed:
                                    ok = False
                                    break
                            if ok:
                                break
                            phi *= 0.5
                            axis_angle_matrix(u, phi, rot)
                    if ok and abs(phi) > 1e-15:
                        q[qa] = cur + s * phi
                        moved = abs(phi)
                        apply = True
            elif t == _SLIDE:
                num = 0.0
                den = 0.0
                for e in range(ne):
                    if act[e] and e_level[e] == level and infl[j, e]:
                        w = e_weight[e]
                        num += w * (
                            (pt[e, 0] - pe[e, 0]) * ax + (pt[e, 1] - pe[e, 1]) * ay + (pt[e, 2] - pe[e, 2]) * az
                        )
                        den += w
                if den > 0.0:
                    cur = q[qa]
                    if s > 0:
                        plo, phi_hi = j_lo[j] - cur, j_hi[j] - cur
                    else:
                        plo, phi_hi = cur - j_hi[j], cur - j_lo[j]
                    d = clamp(num / den * g, -opt.max_step_m, opt.max_step_m)
                    d = clamp(d, min(plo, 0.0), max(phi_hi, 0.0))
                    for r in range(3):
                        for c in range(3):
                            rot[r, c] = 1.0 if r == c else 0.0
                    ok = True
                    if guard:
                        for _ in range(GUARD_TRIES):
                            ok = True
                            for h in range(ne):
                                if not act[h] or e_level[h] >= level or not moves[j, h]:
                                    continue
                                nx = pe[h, 0] + ax * d - pt[h, 0]
                                ny = pe[h, 1] + ay * d - pt[h, 1]
                                nz = pe[h, 2] + az * d - pt[h, 2]
                                allowed = max(e_tol[h], err[h]) + 1e-12
                                if nx * nx + ny * ny + nz * nz > allowed * allowed:
                                    ok = False
                                    break
                            if ok:
                                break
                            d *= 0.5
                    if ok and abs(d) > 1e-15:
                        q[qa] = cur + s * d
                        shift[0], shift[1], shift[2] = ax * d, ay * d, az * d
                        moved = abs(d)
                        apply = True
            elif t == _BALL:
                omega[0] = 0.0
                omega[1] = 0.0
                omega[2] = 0.0
                wsum = 0.0
                for e in range(ne):
                    if not (act[e] and e_level[e] == level and infl[j, e]):
                        continue
                    w = e_weight[e]
                    u[0], u[1], u[2] = pe[e, 0] - px, pe[e, 1] - py, pe[e, 2] - pz
                    v[0], v[1], v[2] = pt[e, 0] - px, pt[e, 1] - py, pt[e, 2] - pz
                    if corrective_rotation(u, v, rv):
                        lw = w * math.sqrt((u[0] ** 2 + u[1] ** 2 + u[2] ** 2) * (v[0] ** 2 + v[1] ** 2 + v[2] ** 2))
                        for c in range(3):
                            omega[c] += lw * rv[c]
                        wsum += lw
                    if has_quat and e_ow[e] > 0.0:
                        for c in range(3):
                            for r in range(3):
                                u[r] = re[e, r, c]
                                v[r] = rt[e, r, c]
                            if corrective_rotation(u, v, rv):
                                wo = w * e_ow[e]
                                for r in range(3):
                                    omega[r] += wo * rv[r]
                                wsum += wo
                if wsum > TINY:
                    norm = 0.0
                    for c in range(3):
                        omega[c] *= g / wsum
                        norm += omega[c] * omega[c]
                    norm = math.sqrt(norm)
                    if norm > opt.max_step_rad:
                        for c in range(3):
                            omega[c] *= opt.max_step_rad / norm
                    ok = False
                    angle = 0.0
                    for _attempt in range(GUARD_TRIES + 1):
                        angle = ball_step(
                            j,
                            s,
                            omega,
                            q,
                            j_qadr,
                            j_limited,
                            j_twist_axis,
                            j_swing_max,
                            j_twist_max,
                            j_total_max,
                            jframe,
                            rot,
                            qn,
                            vec,
                            mat,
                        )
                        ok = not guard or rotation_keeps_higher_levels(
                            level, j, rot, px, py, pz, act, e_level, moves, pe, pt, e_tol, err
                        )
                        if ok:
                            break
                        for c in range(3):
                            omega[c] *= 0.5
                    if ok and angle > 1e-15:
                        for c in range(4):
                            q[qa + c] = qn[c]
                        moved = angle
                        apply = True
                        if s < 0:
                            # The joint's own pre-frame belongs to the moved (root) side.
                            for c in range(3):
                                x0, x1, x2 = jframe[j, 0, c], jframe[j, 1, c], jframe[j, 2, c]
                                for r in range(3):
                                    jframe[j, r, c] = rot[r, 0] * x0 + rot[r, 1] * x1 + rot[r, 2] * x2
        # ---- apply the motion to the moved effectors (and joint frames when needed).
        if apply:
            for e in range(ne):
                if not moves[j, e]:
                    continue
                dx, dy, dz = pe[e, 0] - px, pe[e, 1] - py, pe[e, 2] - pz
                for r in range(3):
                    pe[e, r] = (px, py, pz)[r] + rot[r, 0] * dx + rot[r, 1] * dy + rot[r, 2] * dz + shift[r]
                for c in range(3):
                    x0, x1, x2 = re[e, 0, c], re[e, 1, c], re[e, 2, c]
                    for r in range(3):
                        re[e, r, c] = rot[r, 0] * x0 + rot[r, 1] * x1 + rot[r, 2] * x2
                if act[e]:
                    dx, dy, dz = pe[e, 0] - pt[e, 0], pe[e, 1] - pt[e, 1], pe[e, 2] - pt[e, 2]
                    err[e] = math.sqrt(dx * dx + dy * dy + dz * dz)
                    if has_quat and e_ow[e] > 0.0:
                        oerr[e] = orientation_error(re, rt, e, rel, q4)
            if update_axes:
                for idx in range(mdof_len[j]):
                    k = mdof[j, idx]
                    dx, dy, dz = janchor[k, 0] - px, janchor[k, 1] - py, janchor[k, 2] - pz
                    x0, x1, x2 = jaxis[k, 0], jaxis[k, 1], jaxis[k, 2]
                    for r in range(3):
                        janchor[k, r] = (px, py, pz)[r] + rot[r, 0] * dx + rot[r, 1] * dy + rot[r, 2] * dz + shift[r]
                        jaxis[k, r] = rot[r, 0] * x0 + rot[r, 1] * x1 + rot[r, 2] * x2
                    if j_type[k] == _BALL:  # only ball joints use their pre-joint frame
                        for c in range(3):
                            x0, x1, x2 = jframe[k, 0, c], jframe[k, 1, c], jframe[k, 2, c]
                            for r in range(3):
                                jframe[k, r, c] = rot[r, 0] * x0 + rot[r, 1] * x1 + rot[r, 2] * x2
        count += 1
        # ---- early exit when the level is within tolerance (Listing 1, line 17); `reached`
        # written out, as a call costs reference counting in this loop.
        done = True
        for e in range(ne):
            if e_level[e] == level and act[e]:
                if err[e] > e_tol[e] or (has_quat and e_ow[e] > 0.0 and oerr[e] > otol):
                    done = False
                    break
        if done:
            return
        if mode == BOUNCE_NONE:
            i += 1
            if i >= n:
                return
        elif mode == BOUNCE_BOUNCE:
            i += 1
            if i > prefix:
                prefix += 1
                i = 0
                if prefix >= n:
                    return
        else:
            if moved > opt.smart_threshold_rad and i > 0:
                i = 0
            else:
                i += 1
            if i >= n or count >= budget:
                return


@no_refcount
def sweep(m, pl, slot, st, pt, rt, act, has_quat, opt, guard, update_axes, explore):
    """Every priority level once (unpacks the tuples once for the hot loop).

    Ordered priorities (paper 9.1) run the levels most important first with the guard
    (`run_level`), so that no lower level pulls a higher one off its target. A guard on every
    update can deadlock, though: when a lower level's effector hangs on joints that also carry a
    higher one (the planted leg carries the pelvis and, in double support, the other planted
    foot), every such update is refused. An `explore` sweep therefore first runs the levels
    least important first and unguarded, so the most important level comes last and repairs
    what the lower ones displaced; the guarded pass follows. The solver explores on every sweep
    but the last, so the final state always respects the priorities.
    Without priorities (one level, or EQUAL) a single unguarded pass is made.
    """
    infl = pl.infl[slot]
    moves = pl.moves[slot]
    side = pl.side[slot]
    mdof = pl.mdof[slot]
    mdof_len = pl.mdof_len[slot]
    first = 0 if (guard and explore) else 1
    for p in range(first, 2):
        for k in range(m.nlevels):
            level = m.nlevels - 1 - k if p == 0 else k
            guarded = guard and p == 1
            run_level(
                level,
                pl.lev_order[slot, level],
                pl.lev_len[slot, level],
                opt.bounce,
                infl,
                moves,
                side,
                mdof,
                mdof_len,
                m.e_level,
                m.e_weight,
                m.e_ow,
                m.e_tol,
                m.j_type,
                m.j_qadr,
                m.j_lo,
                m.j_hi,
                m.j_comfort,
                m.j_limited,
                m.j_twist_axis,
                m.j_swing_max,
                m.j_twist_max,
                m.j_total_max,
                st.q,
                st.pe,
                st.re,
                st.err,
                st.oerr,
                st.janchor,
                st.jaxis,
                st.jframe,
                pt,
                rt,
                act,
                has_quat,
                opt,
                guarded,
                update_axes,
                st.ccd_vec,
                st.ccd_mat,
            )
