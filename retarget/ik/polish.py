"""Damped least-squares polish after the CCD sweeps (a CCD + Jacobian hybrid, paper 17).

CCD converges fast to the neighbourhood of a solution and then crawls, especially when joints
sit on their limits. For frames still out of tolerance after the sweeps we take a few
Levenberg-Marquardt steps over the same joints. The Jacobian columns are what a CCD update
already uses: a hinge with world axis a at anchor p moves an effector at x by side * a x (x - p)
per radian (side = -1 for joints between the base and the root, see `reroot`); a ball joint has
three such columns (its pre-joint frame axes); a slide moves it by side * a.

Steps are projected onto the joint ranges (with one active-set round: joints on a bound that
the step pushes outward are frozen and the step re-solved). A step is accepted only when the
weighted squared error drops or, with ordered priorities, when it is better in the
lexicographic order of the priority levels (`lexicographic_better`); otherwise the damping
grows tenfold. With priorities, each step serves one level (the focus) with the levels above it held
(`row_scale`), most important first, each level with its own budget of steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..mjcf import BALL, HINGE, SLIDE
from .fk import refresh
from .jit import no_refcount
from .limits import clamp, clamp_ball
from .rotmath import matmul3_nt, matrix_to_rotvec, quat_mul, quat_normalize, rotvec_to_quat

_BALL, _HINGE, _SLIDE = BALL, HINGE, SLIDE
LEVEL_WEIGHT = 0.1
#: With ordered priorities each step serves the most important unsatisfied level (the focus):
#: its rows weigh 1, the rows of the levels above weigh this much (they are held where they
#: are, a soft null-space projection), the levels below are left for later steps.
HOLD_WEIGHT = 100.0
#: Marquardt's scaled damping gets this floor [m^2/rad^2] (a 3 cm moment arm): a joint that
#: barely moves its effectors (the twist of a nearly straight arm) must not take a huge step.
DAMPING_FLOOR = 1e-3
#: A level counts as satisfied, when steps are compared, within this multiple of its tolerance.
SATISFIED_SLACK = 1.0
#: The focus moves on from a level only once it is within this fraction of its tolerance, so
#: that serving the next level has room before the held one leaves its tolerance.
SETTLED_FRACTION = 0.5
#: A held level out of tolerance may lose this much (relative cost) to serve a lower one.
HELD_SLACK = 1e-3
#: ... or this much absolute cost [m^2] (0.1 mm of error), so a held level near zero is not
#: frozen by round-off-sized changes.
HELD_SLACK_M2 = 1e-8
#: Damping at which the focus level is declared stuck and the next level is served.
STUCK_DAMPING = 10.0


@no_refcount
def cholesky_solve(a, b, x):
    """Solve a x = b for symmetric positive definite a (n, n), overwriting a with its factor.

    The entries below each pivot are computed four rows at a time: each row's dot product keeps
    its own order (the same sums as one row at a time), and the four independent chains run
    side by side instead of waiting on one another.
    """
    n = a.shape[0]
    for k in range(n):
        s = a[k, k]
        for i in range(k):
            s -= a[k, i] * a[k, i]
        if s <= 1e-300:
            s = 1e-300
        d = math.sqrt(s)
        a[k, k] = d
        r = k + 1
        while r + 3 < n:
            s0, s1, s2, s3 = a[r, k], a[r + 1, k], a[r + 2, k], a[r + 3, k]
            for i in range(k):
                aki = a[k, i]
                s0 -= a[r, i] * aki
                s1 -= a[r + 1, i] * aki
                s2 -= a[r + 2, i] * aki
                s3 -= a[r + 3, i] * aki
            a[r, k] = s0 / d
            a[r + 1, k] = s1 / d
            a[r + 2, k] = s2 / d
            a[r + 3, k] = s3 / d
            r += 4
        while r < n:
            s = a[r, k]
            for i in range(k):
                s -= a[r, i] * a[k, i]
            a[r, k] = s / d
            r += 1
    for r in range(n):
        s = b[r]
        for i in range(r):
            s -= a[r, i] * x[i]
        x[r] = s / a[r, r]
    for r in range(n - 1, -1, -1):
        s = x[r]
        for i in range(r + 1, n):
            s -= a[i, r] * x[i]
        x[r] = s / a[r, r]


@no_refcount
def row_scale(level, focus, guard, lower):
    """Squared row weight: with ordered priorities, levels above the focus are held
    (HOLD_WEIGHT), the focus is served (1), the levels below it come along, each `lower` times
    less (0: they wait their turn)."""
    if not guard:
        return 1.0
    if level < focus:
        return HOLD_WEIGHT
    return lower ** (level - focus)


@no_refcount
def _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r, focus, lower, rv, rel):
    cost = 0.0
    for row in range(0, rows_e.shape[0], 3):
        e = rows_e[row]
        scale = row_scale(m.e_level[e], focus, guard, lower)
        if rows_kind[row] == 0:
            w = math.sqrt(m.e_weight[e] * scale)
            for i in range(3):
                r[row + i] = w * (pt[e, i] - st.pe[e, i])
        else:
            w = math.sqrt(m.e_weight[e] * m.e_ow[e] * scale)
            matmul3_nt(rt[e], st.re[e], rel)
            matrix_to_rotvec(rel, rv)
            for i in range(3):
                r[row + i] = w * rv[i]
        for i in range(3):
            cost += r[row + i] * r[row + i]
    return cost


@no_refcount
def fill_jacobian(
    j_type,
    side,
    moves,
    e_level,
    e_weight,
    e_ow,
    jaxis,
    jframe,
    janchor,
    pe,
    col_j,
    col_c,
    nc,
    rows_e,
    rows_kind,
    nr,
    focus,
    guard,
    lower,
    jac,
):
    """jac (nr, nc): the weighted effector motion per unit joint coordinate, d(row) / d(col).

    Column col is joint col_j[col] (for a ball joint, its col_c[col]-th pre-joint frame axis);
    rows come in threes per effector rows_e[row]: position (rows_kind 0, [m per rad or m]) or
    orientation (kind 1, [rad per rad]). A hinge with world axis a at anchor p moves a point x by
    side * a x (x - p) per radian and turns it by side * a; a slide moves it by side * a. Each
    row is scaled by sqrt(weight * row_scale) like the residual, so J dq approximates the change
    of the weighted residual's effector term.
    """
    for row in range(nr):
        for col in range(nc):
            jac[row, col] = 0.0
    for col in range(nc):
        j = col_j[col]
        t = j_type[j]
        sgn = side[j]
        if t == _BALL:
            ax0 = jframe[j, 0, col_c[col]]
            ax1 = jframe[j, 1, col_c[col]]
            ax2 = jframe[j, 2, col_c[col]]
        else:
            ax0, ax1, ax2 = jaxis[j, 0], jaxis[j, 1], jaxis[j, 2]
        p0, p1, p2 = janchor[j, 0], janchor[j, 1], janchor[j, 2]
        for row in range(0, nr, 3):
            e = rows_e[row]
            if not moves[j, e]:
                continue
            scale = row_scale(e_level[e], focus, guard, lower)
            if rows_kind[row] == 0:
                w = sgn * math.sqrt(e_weight[e] * scale)
                if t == _SLIDE:
                    jac[row, col] = w * ax0
                    jac[row + 1, col] = w * ax1
                    jac[row + 2, col] = w * ax2
                else:
                    dx0 = pe[e, 0] - p0
                    dx1 = pe[e, 1] - p1
                    dx2 = pe[e, 2] - p2
                    jac[row, col] = w * (ax1 * dx2 - ax2 * dx1)
                    jac[row + 1, col] = w * (ax2 * dx0 - ax0 * dx2)
                    jac[row + 2, col] = w * (ax0 * dx1 - ax1 * dx0)
            elif t != _SLIDE:
                w = sgn * math.sqrt(e_weight[e] * e_ow[e] * scale)
                jac[row, col] = w * ax0
                jac[row + 1, col] = w * ax1
                jac[row + 2, col] = w * ax2


@no_refcount
def level_costs(e_level, e_weight, e_ow, e_tol, err, oerr, act, has_quat, otol, cost, satisfied, slack=SATISFIED_SLACK):
    """Per priority level: weighted squared error of its active effectors, and whether all of
    them are within `slack` times their tolerance."""
    for level in range(cost.shape[0]):
        cost[level] = 0.0
        satisfied[level] = True
    for e in range(e_level.shape[0]):
        if not act[e]:
            continue
        level = e_level[e]
        c = e_weight[e] * err[e] * err[e]
        if err[e] > slack * e_tol[e]:
            satisfied[level] = False
        if has_quat and e_ow[e] > 0.0:
            c += e_weight[e] * e_ow[e] * oerr[e] * oerr[e]
            if oerr[e] > slack * otol:
                satisfied[level] = False
        cost[level] += c


@no_refcount
def first_unsatisfied(satisfied):
    """Index of the most important level not within tolerance (the number of levels if none)."""
    for level in range(satisfied.shape[0]):
        if not satisfied[level]:
            return level
    return satisfied.shape[0]


@no_refcount
def lexicographic_better(old, new, satisfied_old, satisfied_new, focus, fallback):
    """Ordered priorities (paper 9.1) as a lexicographic comparison of level costs.

    Levels above the focus are held: one out of tolerance (before or after) may not get worse
    by more than HELD_SLACK (relative) or HELD_SLACK_M2 (absolute); one within tolerance on
    both sides cannot object. The
    focus level (the one the step served) then decides: it must get better. Ties (a change
    below a relative 1e-9) pass the decision down, and finally to the total weighted cost.
    """
    for level in range(old.shape[0]):
        eps = 1e-9 * max(old[level], 1e-12)
        if level < focus:
            if (
                not (satisfied_old[level] and satisfied_new[level])
                and new[level] > old[level] * (1.0 + HELD_SLACK) + HELD_SLACK_M2
            ):
                return False
            continue
        if level > focus and satisfied_old[level] and satisfied_new[level]:
            continue
        if new[level] < old[level] - eps:
            return True
        if new[level] > old[level] + eps:
            return False
    return fallback


@no_refcount
def copy_2d(src, dst):
    """dst[:] = src for 2-d arrays of the same shape (a loop: slicing needs numba's runtime)."""
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            dst[i, k] = src[i, k]


@no_refcount
def copy_3d(src, dst):
    """dst[:] = src for 3-d arrays of the same shape."""
    for i in range(src.shape[0]):
        for k in range(src.shape[1]):
            for c in range(src.shape[2]):
                dst[i, k, c] = src[i, k, c]


@no_refcount
def copy_1d(src, dst):
    """dst[:] = src for 1-d arrays of the same shape."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@no_refcount
def save_state(st, kept, kept_eff):
    """Copy the pose, kinematics and effector state of `st` into `kept`, `kept_eff` (`polish`)."""
    copy_1d(st.q, kept_eff[4])
    copy_2d(st.xpos, kept[0])
    copy_3d(st.xmat, kept[1])
    copy_2d(st.janchor, kept[2])
    copy_2d(st.jaxis, kept[3])
    copy_3d(st.jframe, kept[4])
    copy_2d(st.pe, kept_eff[0])
    copy_3d(st.re, kept_eff[1])
    copy_1d(st.err, kept_eff[2])
    copy_1d(st.oerr, kept_eff[3])


@no_refcount
def restore_state(st, kept, kept_eff):
    """The state saved by `save_state` back into `st`."""
    copy_1d(kept_eff[4], st.q)
    copy_2d(kept[0], st.xpos)
    copy_3d(kept[1], st.xmat)
    copy_2d(kept[2], st.janchor)
    copy_2d(kept[3], st.jaxis)
    copy_3d(kept[4], st.jframe)
    copy_2d(kept_eff[0], st.pe)
    copy_3d(kept_eff[1], st.re)
    copy_1d(kept_eff[2], st.err)
    copy_1d(kept_eff[3], st.oerr)


@njit(cache=True)
def polish(m, pl, slot, st, base, bpos, bmat, pt, rt, act, has_quat, opt, guard):
    """Up to opt.polish_iterations LM steps on st.q (state refreshed on return); returns steps."""
    nj = m.j_type.shape[0]
    ne = m.e_body.shape[0]
    # Columns: joints serving an active effector that is out of tolerance -- with priorities,
    # every joint serving an active effector (a satisfied effector's joints must be free to hold
    # it while a lower level moves what it hangs on); rows: every active effector they move.
    otol = opt.orientation_tolerance_rad
    # Tuple members bound once: numba increfs a member on every access inside the loops.
    j_type, j_qadr, j_lo, j_hi = m.j_type, m.j_qadr, m.j_lo, m.j_hi
    e_level, e_weight, e_ow, e_tol = m.e_level, m.e_weight, m.e_ow, m.e_tol
    q, pe, err, oerr, jaxis, jframe = st.q, st.pe, st.err, st.oerr, st.jaxis, st.jframe
    side_s, moves_s, infl_s = pl.side[slot], pl.moves[slot], pl.infl[slot]
    col_j = np.empty(3 * nj, dtype=np.int64)
    col_c = np.empty(3 * nj, dtype=np.int64)
    row_on = np.zeros(ne, dtype=np.bool_)
    nc = 0
    for j in range(nj):
        t = j_type[j]
        if t != _HINGE and t != _SLIDE and t != _BALL:
            continue
        serve = False
        for e in range(ne):
            if (
                act[e]
                and infl_s[j, e]
                and (guard or err[e] > e_tol[e] or (has_quat and e_ow[e] > 0.0 and oerr[e] > otol))
            ):
                serve = True
        if not serve:
            continue
        for e in range(ne):
            if act[e] and moves_s[j, e]:
                row_on[e] = True
        for c in range(3 if t == _BALL else 1):
            col_j[nc] = j
            col_c[nc] = c
            nc += 1
    nr = 0
    for e in range(ne):
        if row_on[e]:
            nr += 6 if (has_quat and e_ow[e] > 0.0) else 3
    if nc == 0 or nr == 0:
        return 0
    rows_e = np.empty(nr, dtype=np.int64)
    rows_kind = np.empty(nr, dtype=np.int64)
    k = 0
    for e in range(ne):
        if row_on[e]:
            for _ in range(3):
                rows_e[k], rows_kind[k] = e, 0
                k += 1
            if has_quat and e_ow[e] > 0.0:
                for _ in range(3):
                    rows_e[k], rows_kind[k] = e, 1
                    k += 1
    # Row blocks (an effector's 3 position or 3 orientation rows) and, per block, the columns
    # that move it: J is zero elsewhere, so the normal equations sum over these pairs only.
    nblk = nr // 3
    blk_n = np.zeros(nblk, dtype=np.int64)
    blk_cols = np.empty((nblk, nc), dtype=np.int64)
    for b in range(nblk):
        e = rows_e[3 * b]
        for col in range(nc):
            if moves_s[col_j[col], e]:
                blk_cols[b, blk_n[b]] = col
                blk_n[b] += 1
    jac = np.zeros((nr, nc))
    r = np.empty(nr)
    r_try = np.empty(nr)
    # Without priorities the damping is a plain lam I, so the step can come from the dual normal
    # equations dx = J^T (J J^T + lam I)^-1 r: the same step, an nr x nr system instead of nc x nc.
    dual = (not guard) and nr < nc
    if dual:
        jjt = np.empty((nr, nr))
        ad = np.empty((nr, nr))
        y = np.empty(nr)
    a = np.empty((nc, nc))
    g = np.empty(nc)
    jtj = np.empty((nc, nc))
    jtr = np.empty(nc)
    dx = np.empty(nc)
    frozen = np.zeros(nc, dtype=np.bool_)
    q_old = st.q.copy()
    err_old = st.err.copy()
    # With priorities a rejected step returns to q_old by forward kinematics from it (which
    # re-places the base, so the pose may differ from q_old in the last bits); that state is kept
    # here: a further rejection with the same focus returns to exactly it again, with the same
    # residual and Jacobian, so it is copied back instead (about a third of the steps on clips
    # whose frames cannot all converge).
    kept = (st.xpos.copy(), st.xmat.copy(), st.janchor.copy(), st.jaxis.copy(), st.jframe.copy())
    kept_eff = (st.pe.copy(), st.re.copy(), st.err.copy(), st.oerr.copy(), st.q.copy())
    kept_focus = -1  # the focus of the kept return state; -1: none since the last accepted step
    rv = np.empty(3)
    rel = np.empty((3, 3))
    dq = np.empty(4)
    qn = np.empty(4)
    qc = np.empty(4)
    lam = opt.polish_damping
    lc_old = np.zeros(m.nlevels)
    lc_new = np.zeros(m.nlevels)
    lsat_new = np.zeros(m.nlevels, dtype=np.bool_)
    lsat_old = np.zeros(m.nlevels, dtype=np.bool_)
    level_costs(e_level, e_weight, e_ow, e_tol, err, oerr, act, has_quat, otol, lc_old, lsat_old)
    settled = np.zeros(m.nlevels, dtype=np.bool_)
    level_costs(e_level, e_weight, e_ow, e_tol, err, oerr, act, has_quat, otol, lc_new, settled, SETTLED_FRACTION)
    focus = first_unsatisfied(settled)
    lower = LEVEL_WEIGHT
    cost = _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r, focus, lower, rv, rel)
    steps = 0
    # Without priorities a rejected step leaves q, J and r as they were: the next attempt only
    # raises the damping (no kinematics refresh, no new Jacobian); `stale` marks st as holding
    # the rejected trial until the end.
    need_jac = True
    stale = False
    # With priorities every level gets its own budget of steps, served most important first.
    budget = opt.polish_iterations * (m.nlevels if guard else 1)
    level_steps = 0
    while steps < budget and focus < m.nlevels:
        steps += 1
        level_steps += 1

        build = need_jac
        if build:
            fill_jacobian(
                j_type,
                side_s,
                moves_s,
                e_level,
                e_weight,
                e_ow,
                jaxis,
                jframe,
                st.janchor,
                pe,
                col_j,
                col_c,
                nc,
                rows_e,
                rows_kind,
                nr,
                focus,
                guard,
                lower,
                jac,
            )
        if dual and build:
            for i in range(nr):
                for i2 in range(i, nr):
                    s = 0.0
                    for col in range(nc):
                        s += jac[i, col] * jac[i2, col]
                    jjt[i, i2] = s
                    jjt[i2, i] = s
        if build and not dual:
            # J^T J (upper triangle) and J^T r, summed block by block, rows in order: the same
            # sums as over every row (the rows left out contribute exact zeros).
            for i in range(nc):
                jtr[i] = 0.0
                for c2 in range(i, nc):
                    jtj[i, c2] = 0.0
            for b in range(nblk):
                n = blk_n[b]
                for row in range(3 * b, 3 * b + 3):
                    rr = r[row]
                    for ii in range(n):
                        i = blk_cols[b, ii]
                        ji = jac[row, i]
                        jtr[i] += ji * rr
                        for kk in range(ii, n):
                            c2 = blk_cols[b, kk]
                            jtj[i, c2] += ji * jac[row, c2]
        need_jac = False
        for i in range(nc):
            frozen[i] = False
        improved = False
        for attempt in range(2):
            if dual:
                # J_f J_f^T + lam I with the frozen columns of J left out (their dx is then 0).
                for i in range(nr):
                    for i2 in range(i, nr):
                        s = jjt[i, i2]
                        if attempt > 0:
                            s = 0.0
                            for col in range(nc):
                                if not frozen[col]:
                                    s += jac[i, col] * jac[i2, col]
                        ad[i, i2] = s
                        ad[i2, i] = s
                    ad[i, i] += lam
                cholesky_solve(ad, r, y)
                for col in range(nc):
                    s = 0.0
                    if not frozen[col]:
                        for row in range(nr):
                            s += jac[row, col] * y[row]
                    dx[col] = s
            # Normal equations with frozen columns removed; one active-set round on the bounds.
            # The sums of every entry do not depend on which other columns are frozen, so they
            # are made once per Jacobian (`jtj`, `jtr`) and the frozen rows and columns zeroed.
            if not dual:
                for i in range(nc):
                    if frozen[i]:
                        g[i] = 0.0
                        for c2 in range(i, nc):
                            a[i, c2] = 0.0
                    else:
                        g[i] = jtr[i]
                        for c2 in range(i, nc):
                            a[i, c2] = 0.0 if frozen[c2] else jtj[i, c2]
            for i in range(nc if not dual else 0):
                for c2 in range(i + 1, nc):
                    a[c2, i] = a[i, c2]
                # With priority levels, Marquardt's scaling (damping relative to each column's
                # curvature), so that the per-level weights do not leave the lower levels frozen
                # by a damping sized for the top one.
                if frozen[i]:
                    a[i, i] += 1.0
                elif guard:
                    a[i, i] += lam * (a[i, i] + DAMPING_FLOOR)
                else:
                    a[i, i] += lam
            if not dual:
                cholesky_solve(a, g, dx)
            # The same cap per update as the CCD sweeps (paper 10: clamp large angular steps).
            biggest = 0.0
            for col in range(nc):
                biggest = max(biggest, abs(dx[col]))
            if biggest > opt.max_step_rad:
                for col in range(nc):
                    dx[col] *= opt.max_step_rad / biggest
            again = False
            for col in range(nc):
                j = col_j[col]
                t = j_type[j]
                if frozen[col] or t == _BALL:
                    continue
                qv = q_old[j_qadr[j]]
                if (qv <= j_lo[j] + 1e-9 and dx[col] < 0.0) or (qv >= j_hi[j] - 1e-9 and dx[col] > 0.0):
                    frozen[col] = True
                    again = True
            if not again:
                break
        # Apply the step to a copy of the start configuration.
        for i in range(q_old.shape[0]):
            q[i] = q_old[i]
        col = 0
        while col < nc:
            j = col_j[col]
            t = j_type[j]
            qa = j_qadr[j]
            if t == _BALL:
                for i in range(3):
                    rv[i] = 0.0 if frozen[col + i] else dx[col + i]
                rotvec_to_quat(rv, dq)
                for i in range(4):
                    qc[i] = q[qa + i]
                quat_normalize(qc)
                quat_mul(dq, qc, qn)
                quat_normalize(qn)
                if m.j_limited[j]:
                    clamp_ball(qn, m.j_twist_axis[j], m.j_swing_max[j], m.j_twist_max[j], m.j_total_max[j])
                for i in range(4):
                    q[qa + i] = qn[i]
                col += 3
            else:
                if not frozen[col]:
                    q[qa] = clamp(q[qa] + dx[col], j_lo[j], j_hi[j])
                col += 1
        refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
        new_cost = _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r_try, focus, lower, rv, rel)
        if guard:
            level_costs(e_level, e_weight, e_ow, e_tol, err, oerr, act, has_quat, otol, lc_new, lsat_new)
            ok = lexicographic_better(lc_old, lc_new, lsat_old, lsat_new, focus, new_cost < cost)
        else:
            ok = new_cost < cost
        if ok:
            cost = new_cost
            for i in range(nr):
                r[i] = r_try[i]
            need_jac = True
            stale = False
            improved = True
            lam = max(lam * 0.3, 1e-9)
            for i in range(q_old.shape[0]):
                q_old[i] = q[i]
            for e in range(ne):
                err_old[e] = err[e]
            kept_focus = -1
            if guard:
                lc_old[:] = lc_new
                lsat_old[:] = lsat_new
                level_costs(
                    e_level, e_weight, e_ow, e_tol, err, oerr, act, has_quat, otol, lc_new, settled, SETTLED_FRACTION
                )
                next_focus = first_unsatisfied(settled)
                if next_focus != focus:
                    focus = next_focus
                    level_steps = 0
                    lam = opt.polish_damping
                    cost = _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r, focus, lower, rv, rel)
            # Every active effector within tolerance (`reached`, written out: a call increfs its
            # array arguments).
            done = True
            for e in range(ne):
                if act[e] and (err[e] > e_tol[e] or (has_quat and e_ow[e] > 0.0 and oerr[e] > otol)):
                    done = False
                    break
            if done:
                break
        else:
            lam *= 10.0
            if guard and lam > STUCK_DAMPING and focus < m.nlevels - 1:
                # The focus cannot improve (a limit, an unreachable target): hold it, serve the next.
                focus += 1
                level_steps = 0
                lam = opt.polish_damping
            if guard and focus == kept_focus:
                restore_state(st, kept, kept_eff)  # r, cost and the Jacobian are still its own
            elif guard:
                for i in range(q_old.shape[0]):
                    q[i] = q_old[i]
                refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
                cost = _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r, focus, lower, rv, rel)
                need_jac = True
                save_state(st, kept, kept_eff)
                kept_focus = focus
            else:
                stale = True
        if guard and level_steps >= opt.polish_iterations and focus < m.nlevels:
            focus += 1  # this level's budget is spent: hold it where it is
            level_steps = 0
            lam = opt.polish_damping
            cost = _residual(m, st, pt, rt, act, has_quat, guard, rows_e, rows_kind, r, focus, lower, rv, rel)
            need_jac = True
        elif not improved and lam > 1e6:
            break
    if stale:
        for i in range(q_old.shape[0]):
            q[i] = q_old[i]
        refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
    return steps
