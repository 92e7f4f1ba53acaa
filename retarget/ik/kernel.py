"""The compiled per-clip driver: frames in order, warm start, sweeps, polish, restarts.

Per frame: start from the previous frame's solution (or the frame's own init), clamp into the
ranges, place the base, optionally set knees/elbows analytically (law of cosines), then run CCD
sweeps -- one forward-kinematics pass per sweep, every priority level once -- until every active
effector is within tolerance or the sweep cap. Frames still out of tolerance get the LM polish,
and, when a joint of an unsatisfied chain sits on a limit, up to `restarts` further attempts from
randomly perturbed poses (paper 7) seeded per frame, keeping the best. `limit_steps` solves
frames of a finished clip again with every joint bounded near the previous frame's value.

Reference counting: numba increfs and decrefs (atomically) every array argument of a call and
every view it makes. The kernels that allocate nothing -- forward kinematics (`fk`), the polish's
linear algebra and level bookkeeping, the tolerance checks, the rotation primitives (`rotmath`,
`limits`) -- are therefore compiled without numba's runtime (`_nrt=False`): measured with perf,
those pairs were 22% of the solver's time. Such a kernel may not allocate or call one that does.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..mjcf import BALL, HINGE, SLIDE
from .ccd import reached, sweep
from .fk import refresh
from .jit import no_refcount
from .limits import best_hinge_step, clamp, clamp_ball
from .polish import LEVEL_WEIGHT, polish
from .rotmath import quat_angle, quat_mul, quat_normalize, rotvec_to_quat

_BALL, _HINGE, _SLIDE = BALL, HINGE, SLIDE
#: Bounded re-solves keep this share of the allowance, so solver rounding never crosses it.
STEP_MARGIN = 0.98
#: A kept effector of `limit_steps` may end this much farther from its goal than the frame's
#: own pose had it [m]: a foot pushed further changes whether it touches the floor (the foot
#: measure's touch distance, `validation.foot_geometry.TOUCH_M`); less is left to the bounds.
KEPT_SLACK_M = 5e-3

#: Per-solve scratch, allocated once and reused for every frame.
#: q (nq,) the pose being solved; xpos (B, 3) world body positions [m]; xmat (B, 3, 3) world body
#: rotations; janchor (J, 3) world joint anchors [m]; jaxis (J, 3) world joint axes; jframe
#: (J, 3, 3) world joint frames (ball joints); pe (E, 3) effector points [m]; re (E, 3, 3)
#: effector frames; err (E,) position errors [m]; oerr (E,) orientation errors [rad];
#: fk_scratch (3, 3, 3) temporaries of the forward-kinematics pass; ccd_vec (12, 4) and ccd_mat
#: (4, 3, 3) temporaries of the CCD joint updates (`ccd.run_level`, `ccd.ball_step`).
State = namedtuple(
    "State",
    [
        "q",
        "xpos",
        "xmat",
        "janchor",
        "jaxis",
        "jframe",
        "pe",
        "re",
        "err",
        "oerr",
        "fk_scratch",
        "ccd_vec",
        "ccd_mat",
    ],
)

Opts = namedtuple(
    "Opts",
    [
        "max_sweeps",
        "orientation_tolerance_rad",
        "bounce",
        "smart_threshold_rad",
        "bias",
        "bias_feedback_m",
        "bias_min",
        "bias_max",
        "max_step_rad",
        "max_step_m",
        "restarts",
        "restart_spread",
        "seed",
        "polish",
        "polish_iterations",
        "polish_damping",
        "two_bone_init",
        "warm_start",
    ],
)


def make_state(nq: int, nb: int, nj: int, ne: int) -> State:
    return State(
        q=np.zeros(nq),
        xpos=np.zeros((nb, 3)),
        xmat=np.zeros((nb, 3, 3)),
        janchor=np.zeros((nj, 3)),
        jaxis=np.zeros((nj, 3)),
        jframe=np.zeros((nj, 3, 3)),
        pe=np.zeros((ne, 3)),
        re=np.zeros((ne, 3, 3)),
        err=np.zeros(ne),
        oerr=np.zeros(ne),
        fk_scratch=np.zeros((3, 3, 3)),
        ccd_vec=np.zeros((12, 4)),
        ccd_mat=np.zeros((4, 3, 3)),
    )


@njit(cache=True)
def clamp_into_range(m, q):
    for j in range(m.j_type.shape[0]):
        t = m.j_type[j]
        a = m.j_qadr[j]
        if t == _HINGE or t == _SLIDE:
            q[a] = clamp(q[a], m.j_lo[j], m.j_hi[j])
        elif t == _BALL:
            quat_normalize(q[a : a + 4])
            if m.j_limited[j]:
                clamp_ball(q[a : a + 4], m.j_twist_axis[j], m.j_swing_max[j], m.j_twist_max[j], m.j_total_max[j])


@njit(cache=True)
def two_bone(m, pl, slot, st, pt, act):
    """Set each effector's knee-like hinge so |hip - effector| = |hip - target| (law of cosines).

    With h = hip - knee and p = effector - knee split into parts along the knee axis a and
    perpendicular to it, |hip - effector|^2 = |h_a - p_a|^2 + |h_p|^2 + |p_p|^2 - 2 |h_p||p_p| cos(g)
    with g the angle between h_p and p_p; the bend keeping the current bend direction (and the
    range) wins. Returns True when a knee moved (the caller refreshes the kinematics).
    """
    moved = False
    ne = m.e_body.shape[0]
    for e in range(ne):
        kj = pl.knee[e]
        hj = pl.hip[e]
        if kj < 0 or not act[e] or pl.side[slot, kj] < 0 or pl.side[slot, hj] < 0:
            continue
        if not (pl.infl[slot, kj, e] and pl.infl[slot, hj, e]):
            continue
        claimed = False
        for e2 in range(e):
            if pl.knee[e2] == kj and act[e2]:
                claimed = True
        if claimed:
            continue
        # Scalars, not small arrays: no allocation or refcounting per effector.
        a0, a1, a2 = st.jaxis[kj, 0], st.jaxis[kj, 1], st.jaxis[kj, 2]
        k0, k1, k2 = st.janchor[kj, 0], st.janchor[kj, 1], st.janchor[kj, 2]
        hp0, hp1, hp2 = st.janchor[hj, 0], st.janchor[hj, 1], st.janchor[hj, 2]
        h0, h1, h2 = hp0 - k0, hp1 - k1, hp2 - k2
        p0, p1, p2 = st.pe[e, 0] - k0, st.pe[e, 1] - k1, st.pe[e, 2] - k2
        ha = h0 * a0 + h1 * a1 + h2 * a2
        pa = p0 * a0 + p1 * a1 + p2 * a2
        hperp = (h0 - ha * a0, h1 - ha * a1, h2 - ha * a2)
        pperp = (p0 - pa * a0, p1 - pa * a1, p2 - pa * a2)
        nh = math.sqrt(hperp[0] ** 2 + hperp[1] ** 2 + hperp[2] ** 2)
        npp = math.sqrt(pperp[0] ** 2 + pperp[1] ** 2 + pperp[2] ** 2)
        if nh < 1e-6 or npp < 1e-6:
            continue
        d = (pt[e, 0] - hp0, pt[e, 1] - hp1, pt[e, 2] - hp2)
        d2 = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
        c = (nh * nh + npp * npp + (ha - pa) ** 2 - d2) / (2.0 * nh * npp)
        c = clamp(c, -1.0, 1.0)
        g_des = math.atan2(math.sqrt(max(0.0, 1.0 - c * c)), c)
        cr = (
            hperp[1] * pperp[2] - hperp[2] * pperp[1],
            hperp[2] * pperp[0] - hperp[0] * pperp[2],
            hperp[0] * pperp[1] - hperp[1] * pperp[0],
        )
        g_cur = math.atan2(
            cr[0] * a0 + cr[1] * a1 + cr[2] * a2, hperp[0] * pperp[0] + hperp[1] * pperp[1] + hperp[2] * pperp[2]
        )
        qa = m.j_qadr[kj]
        cur = st.q[qa]
        best = 0.0
        best_score = 1e300
        for sgn in (-1.0, 1.0):
            step = best_hinge_step(sgn * g_des - g_cur, m.j_lo[kj] - cur, m.j_hi[kj] - cur)
            # Residual bend error after the (range-limited) step, plus a small preference for
            # small steps so the bend direction is kept when both reach.
            score = abs(math.cos(g_cur + step) - c) + 1e-3 * abs(step)
            if score < best_score:
                best_score = score
                best = step
        if abs(best) > 1e-12:
            st.q[qa] = cur + best
            moved = True
    return moved


@no_refcount
def all_done(m, st, act, has_quat, otol):
    """Every active effector is within tolerance (`reached`)."""
    err, oerr, e_tol, e_ow = st.err, st.oerr, m.e_tol, m.e_ow
    for e in range(e_tol.shape[0]):
        if not reached(e, act, err, oerr, e_tol, e_ow, has_quat, otol):
            return False
    return True


@no_refcount
def frame_cost(m, st, act, has_quat, otol, guard):
    """Weighted squared excess over tolerance (0 for a solved frame); restarts keep the least."""
    cost = 0.0
    for e in range(m.e_body.shape[0]):
        if not act[e]:
            continue
        scale = LEVEL_WEIGHT ** m.e_level[e] if guard else 1.0
        x = max(0.0, st.err[e] - m.e_tol[e])
        cost += m.e_weight[e] * scale * x * x
        if has_quat and m.e_ow[e] > 0.0:
            y = max(0.0, st.oerr[e] - otol)
            cost += m.e_weight[e] * m.e_ow[e] * scale * y * y
    return cost


@njit(cache=True)
def stuck_at_limit(m, pl, slot, st, act, has_quat, otol):
    """An unsatisfied effector has a joint of its chain on a range end."""
    for e in range(m.e_body.shape[0]):
        if reached(e, act, st.err, st.oerr, m.e_tol, m.e_ow, has_quat, otol):
            continue
        for j in range(m.j_type.shape[0]):
            if not pl.infl[slot, j, e]:
                continue
            t = m.j_type[j]
            a = m.j_qadr[j]
            if t == _HINGE or t == _SLIDE:
                if st.q[a] <= m.j_lo[j] + 1e-6 or st.q[a] >= m.j_hi[j] - 1e-6:
                    return True
            elif t == _BALL and m.j_limited[j]:
                if quat_angle(st.q[a : a + 4]) >= m.j_total_max[j] - 1e-6:
                    return True
    return False


@njit(cache=True)
def perturb(m, pl, slot, st, act, has_quat, otol, spread):
    """Random offsets (uniform, +-spread of the range) on joints of unsatisfied chains."""
    nj = m.j_type.shape[0]
    rv = np.empty(3)
    dq = np.empty(4)
    qn = np.empty(4)
    for j in range(nj):
        serve = False
        for e in range(m.e_body.shape[0]):
            if pl.infl[slot, j, e] and not reached(e, act, st.err, st.oerr, m.e_tol, m.e_ow, has_quat, otol):
                serve = True
        if not serve:
            continue
        t = m.j_type[j]
        a = m.j_qadr[j]
        if t == _HINGE or t == _SLIDE:
            width = min(m.j_hi[j] - m.j_lo[j], 2.0 * math.pi if t == _HINGE else 1.0)
            st.q[a] = clamp(st.q[a] + spread * width * (2.0 * np.random.random() - 1.0), m.j_lo[j], m.j_hi[j])
        elif t == _BALL:
            for i in range(3):
                rv[i] = spread * m.j_total_max[j] * (2.0 * np.random.random() - 1.0)
            rotvec_to_quat(rv, dq)
            quat_mul(dq, st.q[a : a + 4], qn)
            st.q[a : a + 4] = qn
    clamp_into_range(m, st.q)


@njit(cache=True)
def attempt(m, pl, slot, st, base, bpos, bmat, pt, rt, act, has_quat, opt, guard, update_axes):
    """Two-bone init, sweeps and polish from st.q; returns iterations used."""
    otol = opt.orientation_tolerance_rad
    refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
    if opt.two_bone_init and not all_done(m, st, act, has_quat, otol):
        if two_bone(m, pl, slot, st, pt, act):
            refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
    iters = 0
    while iters < opt.max_sweeps and not all_done(m, st, act, has_quat, otol):
        sweep(m, pl, slot, st, pt, rt, act, has_quat, opt, guard, update_axes, iters < opt.max_sweeps - 1)
        iters += 1
        refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
    if opt.polish and not all_done(m, st, act, has_quat, otol):
        iters += polish(m, pl, slot, st, base, bpos, bmat, pt, rt, act, has_quat, opt, guard)
    return iters


@njit(cache=True)
def solve_loaded_frame(
    m,
    pl,
    opt,
    guard,
    update_axes,
    f,
    slot,
    bpos,
    bmat,
    pt,
    rt,
    act,
    has_quat,
    st,
    best_q,
    qout,
    err_out,
    oerr_out,
    iters_out,
    succ_out,
):
    """Solve frame f from the pose already in st.q; write its row of the outputs."""
    otol = opt.orientation_tolerance_rad
    base = pl.base_body[slot]
    clamp_into_range(m, st.q)
    iters = attempt(m, pl, slot, st, base, bpos, bmat, pt, rt, act, has_quat, opt, guard, update_axes)
    if (
        opt.restarts > 0
        and not all_done(m, st, act, has_quat, otol)
        and stuck_at_limit(m, pl, slot, st, act, has_quat, otol)
    ):
        np.random.seed((opt.seed * 1000003 + f) % 2147483647)
        best_cost = frame_cost(m, st, act, has_quat, otol, guard)
        best_q[:] = st.q
        for _ in range(opt.restarts):
            perturb(m, pl, slot, st, act, has_quat, otol, opt.restart_spread)
            iters += attempt(m, pl, slot, st, base, bpos, bmat, pt, rt, act, has_quat, opt, guard, update_axes)
            c = frame_cost(m, st, act, has_quat, otol, guard)
            if c < best_cost:
                best_cost = c
                best_q[:] = st.q
            if best_cost <= 0.0:
                break
            st.q[:] = best_q
            refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
        st.q[:] = best_q
        refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat)
    for i in range(st.q.shape[0]):
        qout[f, i] = st.q[i]
    for e in range(m.e_body.shape[0]):
        err_out[f, e] = st.err[e]
        oerr_out[f, e] = st.oerr[e]
    iters_out[f] = iters
    succ_out[f] = all_done(m, st, act, has_quat, otol)


@njit(cache=True)
def solve_frames(
    m,
    pl,
    opt,
    guard,
    update_axes,
    slots,
    base_pos,
    base_mat,
    targets,
    tmats,
    active,
    has_quat,
    qinit,
    st,
    qout,
    err_out,
    oerr_out,
    iters_out,
    succ_out,
):
    """Solve frames in order; outputs qout (F, nq), err_out/oerr_out (F, E), iters_out, succ_out (F,)."""
    best_q = np.empty(qinit.shape[1])
    for f in range(targets.shape[0]):
        src = qout[f - 1] if (opt.warm_start and f > 0) else qinit[f]
        st.q[:] = src
        solve_loaded_frame(
            m,
            pl,
            opt,
            guard,
            update_axes,
            f,
            slots[f],
            base_pos[f],
            base_mat[f],
            targets[f],
            tmats[f],
            active[f],
            has_quat,
            st,
            best_q,
            qout,
            err_out,
            oerr_out,
            iters_out,
            succ_out,
        )


@no_refcount
def moves_kept(pl, slot, j, kept, act):
    """Joint j moves an active effector of `kept` (E,) bool with the base of `slot`."""
    for e in range(kept.shape[0]):
        if kept[e] and act[e] and pl.infl[slot, j, e]:
            return True
    return False


@njit(cache=True)
def limit_steps(
    m,
    pl,
    opt,
    guard,
    update_axes,
    slots,
    base_pos,
    base_mat,
    targets,
    tmats,
    active,
    has_quat,
    joints,
    allowed,
    kept,
    st,
    qout,
    err_out,
    oerr_out,
    iters_out,
    succ_out,
):
    """Re-solve, in order, the frames of the solved clip (qout...) whose hinge/slide `joints` step
    from the previous frame by more than `allowed` (F-1, C): from that frame's own pose moved
    within the allowance, every such joint bounded to the previous frame's value +- its
    allowance. The effectors of `kept` (E,) bool may not end farther from their goals than the
    frame's own pose had them (or their tolerance): if the bounds push one of them off, the
    joints that move it are freed and the frame solved again, and if that still does, those
    joints take the frame's own pose (their jump stays) and the others their bounded values.
    Returns how many frames were solved again."""
    best_q = np.empty(qout.shape[1])
    own_q = np.empty(qout.shape[1])
    own_err = np.empty(err_out.shape[1])
    own_oerr = np.empty(oerr_out.shape[1])
    lo0 = m.j_lo.copy()
    hi0 = m.j_hi.copy()
    count = 0
    for f in range(1, targets.shape[0]):
        jump = False
        for c in range(joints.shape[0]):
            a = m.j_qadr[joints[c]]
            if abs(qout[f, a] - qout[f - 1, a]) > allowed[f - 1, c]:
                jump = True
                break
        if not jump:
            continue
        for i in range(own_q.shape[0]):
            own_q[i] = qout[f, i]
        for e in range(own_err.shape[0]):
            own_err[e] = err_out[f, e]
            own_oerr[e] = oerr_out[f, e]
        own_iters = iters_out[f]
        for c in range(joints.shape[0]):
            j = joints[c]
            a = m.j_qadr[j]
            prev = qout[f - 1, a]
            step = STEP_MARGIN * allowed[f - 1, c]
            lo = max(lo0[j], prev - step)
            hi = min(hi0[j], prev + step)
            if lo > hi:
                lo = hi = clamp(prev, lo0[j], hi0[j])
            m.j_lo[j] = lo
            m.j_hi[j] = hi
        spent = own_iters
        for attempt_no in range(2):
            if attempt_no == 1:
                # The bounds pushed a kept effector off: free the joints that move one.
                for c in range(joints.shape[0]):
                    j = joints[c]
                    if moves_kept(pl, slots[f], j, kept, active[f]):
                        m.j_lo[j] = lo0[j]
                        m.j_hi[j] = hi0[j]
            for i in range(own_q.shape[0]):
                st.q[i] = own_q[i]
            for c in range(joints.shape[0]):
                j = joints[c]
                a = m.j_qadr[j]
                st.q[a] = clamp(st.q[a], m.j_lo[j], m.j_hi[j])
            solve_loaded_frame(
                m,
                pl,
                opt,
                guard,
                update_axes,
                f,
                slots[f],
                base_pos[f],
                base_mat[f],
                targets[f],
                tmats[f],
                active[f],
                has_quat,
                st,
                best_q,
                qout,
                err_out,
                oerr_out,
                iters_out,
                succ_out,
            )
            spent += iters_out[f]
            pushed_off = False
            for e in range(kept.shape[0]):
                if kept[e] and active[f, e]:
                    # Position and orientation error in metres, orientation weighed as the
                    # solver weighs it (an orientation weight w counts 1 rad as sqrt(w) m).
                    turn = np.sqrt(m.e_ow[e]) if has_quat else 0.0
                    placed = err_out[f, e] + turn * oerr_out[f, e]
                    own = max(own_err[e] + turn * own_oerr[e], m.e_tol[e])
                    if placed > own + KEPT_SLACK_M:
                        pushed_off = True
                        break
            if not pushed_off:
                break
        if pushed_off:
            # The joints that move a kept effector take the frame's own pose (the kept effectors
            # are where it had them); the others keep their bounded values, so a trunk and arms
            # hanging from the pelvis do not jump with the legs.
            for j in range(m.j_type.shape[0]):
                t = m.j_type[j]
                if t != _HINGE and t != _SLIDE and t != _BALL:
                    continue  # the free root is placed by the base
                if moves_kept(pl, slots[f], j, kept, active[f]):
                    a = m.j_qadr[j]
                    for i in range(a, a + (4 if t == _BALL else 1)):
                        st.q[i] = own_q[i]
            refresh(m, st, pl.base_body[slots[f]], base_pos[f], base_mat[f], targets[f], tmats[f], active[f], has_quat)
            for i in range(st.q.shape[0]):
                qout[f, i] = st.q[i]
            for e in range(err_out.shape[1]):
                err_out[f, e] = st.err[e]
                oerr_out[f, e] = st.oerr[e]
            succ_out[f] = all_done(m, st, active[f], has_quat, opt.orientation_tolerance_rad)
        iters_out[f] = spent
        m.j_lo[:] = lo0
        m.j_hi[:] = hi0
        count += 1
    return count
