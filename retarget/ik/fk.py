"""Compiled forward kinematics equal to `mj_kinematics`, plus base placement for re-rooting.

`forward` fills world body poses and each joint's world anchor, axis and pre-joint frame
(the body frame just before the joint is applied; ball joints need it to convert a world
rotation into the joint's local rotation). `place_base` then moves the free-joint subtree
rigidly so that the base body sits at its requested world pose, and writes the matching free
joint into qpos: this is how a solution found "from a planted foot" becomes a pelvis-rooted
MuJoCo qpos.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..mjcf import BALL, FREE, HINGE, SLIDE
from .jit import no_refcount
from .rotmath import axis_angle_matrix_xyz, matmul3, matrix_angle, matrix_to_quat, matrix_to_quat_at, quat_to_matrix_at

_FREE, _BALL, _SLIDE, _HINGE = FREE, BALL, SLIDE, HINGE


@no_refcount
def forward(
    b_parent,
    b_pos,
    b_mat,
    b_jntadr,
    b_jntnum,
    j_type,
    j_qadr,
    j_pos,
    j_axis,
    j_q0,
    qpos,
    xpos,
    xmat,
    janchor,
    jaxis,
    jframe,
    scratch,
):
    """World poses for qpos (model arrays as in `ModelArrays`). scratch: (3, 3, 3) work matrices."""
    forward_upto(
        b_parent,
        b_pos,
        b_mat,
        b_jntadr,
        b_jntnum,
        j_type,
        j_qadr,
        j_pos,
        j_axis,
        j_q0,
        qpos,
        xpos,
        xmat,
        janchor,
        jaxis,
        jframe,
        scratch,
        b_parent.shape[0],
    )


@no_refcount
def forward_upto(
    b_parent,
    b_pos,
    b_mat,
    b_jntadr,
    b_jntnum,
    j_type,
    j_qadr,
    j_pos,
    j_axis,
    j_q0,
    qpos,
    xpos,
    xmat,
    janchor,
    jaxis,
    jframe,
    scratch,
    nb,
):
    """`forward` for bodies 0..nb-1 only (parents precede children; the rest are left as they were)."""
    for i in range(3):
        xpos[0, i] = 0.0
        for k in range(3):
            xmat[0, i, k] = 1.0 if i == k else 0.0
    mat = scratch[0]
    rloc = scratch[1]
    tmp = scratch[2]
    for b in range(1, nb):
        p = b_parent[b]
        px = xpos[p, 0] + xmat[p, 0, 0] * b_pos[b, 0] + xmat[p, 0, 1] * b_pos[b, 1] + xmat[p, 0, 2] * b_pos[b, 2]
        py = xpos[p, 1] + xmat[p, 1, 0] * b_pos[b, 0] + xmat[p, 1, 1] * b_pos[b, 1] + xmat[p, 1, 2] * b_pos[b, 2]
        pz = xpos[p, 2] + xmat[p, 2, 0] * b_pos[b, 0] + xmat[p, 2, 1] * b_pos[b, 1] + xmat[p, 2, 2] * b_pos[b, 2]
        # Scalar indexing throughout (no row views): every view costs an atomic incref/decref pair.
        for i in range(3):
            for k in range(3):
                mat[i, k] = (
                    xmat[p, i, 0] * b_mat[b, 0, k] + xmat[p, i, 1] * b_mat[b, 1, k] + xmat[p, i, 2] * b_mat[b, 2, k]
                )
        start = b_jntadr[b]
        for j in range(start, start + b_jntnum[b]):
            t = j_type[j]
            a = j_qadr[j]
            if t == _FREE:
                px, py, pz = qpos[a], qpos[a + 1], qpos[a + 2]
                quat_to_matrix_at(qpos, a + 3, mat)
                janchor[j, 0], janchor[j, 1], janchor[j, 2] = px, py, pz
                for i in range(3):
                    jaxis[j, i] = 0.0
                    for k in range(3):
                        jframe[j, i, k] = mat[i, k]
                continue
            jp0, jp1, jp2 = j_pos[j, 0], j_pos[j, 1], j_pos[j, 2]
            ax = px + mat[0, 0] * jp0 + mat[0, 1] * jp1 + mat[0, 2] * jp2
            ay = py + mat[1, 0] * jp0 + mat[1, 1] * jp1 + mat[1, 2] * jp2
            az = pz + mat[2, 0] * jp0 + mat[2, 1] * jp1 + mat[2, 2] * jp2
            janchor[j, 0], janchor[j, 1], janchor[j, 2] = ax, ay, az
            for i in range(3):
                jaxis[j, i] = mat[i, 0] * j_axis[j, 0] + mat[i, 1] * j_axis[j, 1] + mat[i, 2] * j_axis[j, 2]
            if t == _BALL:
                # Only ball joints use their pre-joint frame (hinge/slide frames stay unset).
                for i in range(3):
                    for k in range(3):
                        jframe[j, i, k] = mat[i, k]
            if t == _SLIDE:
                d = qpos[a] - j_q0[j]
                px += jaxis[j, 0] * d
                py += jaxis[j, 1] * d
                pz += jaxis[j, 2] * d
                continue
            if t == _HINGE:
                axis_angle_matrix_xyz(j_axis[j, 0], j_axis[j, 1], j_axis[j, 2], qpos[a] - j_q0[j], rloc)
            else:
                quat_to_matrix_at(qpos, a, rloc)
            matmul3(mat, rloc, tmp)
            for i in range(3):
                for k in range(3):
                    mat[i, k] = tmp[i, k]
            px = ax - (mat[0, 0] * jp0 + mat[0, 1] * jp1 + mat[0, 2] * jp2)
            py = ay - (mat[1, 0] * jp0 + mat[1, 1] * jp1 + mat[1, 2] * jp2)
            pz = az - (mat[2, 0] * jp0 + mat[2, 1] * jp1 + mat[2, 2] * jp2)
        xpos[b, 0], xpos[b, 1], xpos[b, 2] = px, py, pz
        for i in range(3):
            for k in range(3):
                xmat[b, i, k] = mat[i, k]


@no_refcount
def place_base(
    free_jnt,
    free_body,
    free_sub,
    b_jntadr,
    b_jntnum,
    j_type,
    j_qadr,
    base,
    base_pos,
    base_mat,
    qpos,
    xpos,
    xmat,
    janchor,
    jaxis,
    jframe,
    scratch,
):
    """Move the free-joint subtree rigidly so body `base` has world pose (base_pos, base_mat).

    Updates qpos's free joint accordingly. No-op for a fixed-base model (base is the world).
    Scalar indexing only (a row view costs an atomic incref/decref pair, and this runs on every
    forward-kinematics pass); only ball and free joints carry a pre-joint frame.
    """
    if free_jnt < 0:
        return
    rc = scratch[0]
    for i in range(3):
        for k in range(3):
            rc[i, k] = (
                base_mat[i, 0] * xmat[base, k, 0]
                + base_mat[i, 1] * xmat[base, k, 1]
                + base_mat[i, 2] * xmat[base, k, 2]
            )
    bx, by, bz = xpos[base, 0], xpos[base, 1], xpos[base, 2]
    pc0 = base_pos[0] - (rc[0, 0] * bx + rc[0, 1] * by + rc[0, 2] * bz)
    pc1 = base_pos[1] - (rc[1, 0] * bx + rc[1, 1] * by + rc[1, 2] * bz)
    pc2 = base_pos[2] - (rc[2, 0] * bx + rc[2, 1] * by + rc[2, 2] * bz)
    for idx in range(free_sub.shape[0]):
        b = free_sub[idx]
        x, y, z = xpos[b, 0], xpos[b, 1], xpos[b, 2]
        xpos[b, 0] = (rc[0, 0] * x + rc[0, 1] * y + rc[0, 2] * z) + pc0
        xpos[b, 1] = (rc[1, 0] * x + rc[1, 1] * y + rc[1, 2] * z) + pc1
        xpos[b, 2] = (rc[2, 0] * x + rc[2, 1] * y + rc[2, 2] * z) + pc2
        for k in range(3):
            x, y, z = xmat[b, 0, k], xmat[b, 1, k], xmat[b, 2, k]
            for i in range(3):
                xmat[b, i, k] = rc[i, 0] * x + rc[i, 1] * y + rc[i, 2] * z
        start = b_jntadr[b]
        for j in range(start, start + b_jntnum[b]):
            x, y, z = janchor[j, 0], janchor[j, 1], janchor[j, 2]
            janchor[j, 0] = (rc[0, 0] * x + rc[0, 1] * y + rc[0, 2] * z) + pc0
            janchor[j, 1] = (rc[1, 0] * x + rc[1, 1] * y + rc[1, 2] * z) + pc1
            janchor[j, 2] = (rc[2, 0] * x + rc[2, 1] * y + rc[2, 2] * z) + pc2
            x, y, z = jaxis[j, 0], jaxis[j, 1], jaxis[j, 2]
            for i in range(3):
                jaxis[j, i] = rc[i, 0] * x + rc[i, 1] * y + rc[i, 2] * z
            if j_type[j] == _BALL or j_type[j] == _FREE:
                for k in range(3):
                    x, y, z = jframe[j, 0, k], jframe[j, 1, k], jframe[j, 2, k]
                    for i in range(3):
                        jframe[j, i, k] = rc[i, 0] * x + rc[i, 1] * y + rc[i, 2] * z
    fb = free_body
    a = j_qadr[free_jnt]
    for i in range(3):
        qpos[a + i] = xpos[fb, i]
    matrix_to_quat_at(xmat, fb, qpos, a + 3)


@no_refcount
def effector_state(e_body, e_point, xpos, xmat, pe, re):
    """World effector points pe (E, 3) and frames re (E, 3, 3)."""
    for e in range(e_body.shape[0]):
        b = e_body[e]
        p0, p1, p2 = e_point[e, 0], e_point[e, 1], e_point[e, 2]
        for i in range(3):
            pe[e, i] = xpos[b, i] + xmat[b, i, 0] * p0 + xmat[b, i, 1] * p1 + xmat[b, i, 2] * p2
            for k in range(3):
                re[e, i, k] = xmat[b, i, k]


@no_refcount
def effector_errors(pe, re, pt, rt, act, has_quat, err, oerr, scratch):
    """Position error err (E,) [m] and orientation error oerr (E,) [rad]; 0 when inactive."""
    rel = scratch[0]
    for e in range(pe.shape[0]):
        if not act[e]:
            err[e] = 0.0
            oerr[e] = 0.0
            continue
        dx = pe[e, 0] - pt[e, 0]
        dy = pe[e, 1] - pt[e, 1]
        dz = pe[e, 2] - pt[e, 2]
        err[e] = math.sqrt(dx * dx + dy * dy + dz * dz)
        if has_quat:
            for i in range(3):
                for k in range(3):
                    rel[i, k] = rt[e, i, 0] * re[e, k, 0] + rt[e, i, 1] * re[e, k, 1] + rt[e, i, 2] * re[e, k, 2]
            oerr[e] = matrix_angle(rel)
        else:
            oerr[e] = 0.0


@no_refcount
def refresh(m, st, base, bpos, bmat, pt, rt, act, has_quat):
    """Forward kinematics from st.q, base placement, effector state and errors (compiled without
    reference counting, see `kernel`: the model and state tuples cost nothing to pass)."""
    if base == m.free_body and m.free_jnt >= 0:
        # The base is the free joint's own body: writing its pose into the free joint places it
        # (the rigid move of `place_base` would be the identity after forward kinematics).
        a = m.j_qadr[m.free_jnt]
        for i in range(3):
            st.q[a + i] = bpos[i]
        matrix_to_quat(bmat, st.q[a + 3 : a + 7])
        forward(
            m.b_parent,
            m.b_pos,
            m.b_mat,
            m.b_jntadr,
            m.b_jntnum,
            m.j_type,
            m.j_qadr,
            m.j_pos,
            m.j_axis,
            m.j_q0,
            st.q,
            st.xpos,
            st.xmat,
            st.janchor,
            st.jaxis,
            st.jframe,
            st.fk_scratch,
        )
    else:
        forward(
            m.b_parent,
            m.b_pos,
            m.b_mat,
            m.b_jntadr,
            m.b_jntnum,
            m.j_type,
            m.j_qadr,
            m.j_pos,
            m.j_axis,
            m.j_q0,
            st.q,
            st.xpos,
            st.xmat,
            st.janchor,
            st.jaxis,
            st.jframe,
            st.fk_scratch,
        )
        place_base(
            m.free_jnt,
            m.free_body,
            m.free_sub,
            m.b_jntadr,
            m.b_jntnum,
            m.j_type,
            m.j_qadr,
            base,
            bpos,
            bmat,
            st.q,
            st.xpos,
            st.xmat,
            st.janchor,
            st.jaxis,
            st.jframe,
            st.fk_scratch,
        )
    effector_state(m.e_body, m.e_point, st.xpos, st.xmat, st.pe, st.re)
    effector_errors(st.pe, st.re, pt, rt, act, has_quat, st.err, st.oerr, st.fk_scratch)


@njit(cache=True)
def body_poses(
    b_parent, b_pos, b_mat, b_jntadr, b_jntnum, j_type, j_qadr, j_pos, j_axis, j_q0, qpos, bodies, out_pos, out_mat
):
    """World pose of body bodies[f] for each frame qpos[f]: out_pos (F, 3), out_mat (F, 3, 3)."""
    nb = b_parent.shape[0]
    nj = j_type.shape[0]
    xpos = np.zeros((nb, 3))
    xmat = np.zeros((nb, 3, 3))
    janchor = np.zeros((nj, 3))
    jaxis = np.zeros((nj, 3))
    jframe = np.zeros((nj, 3, 3))
    scratch = np.zeros((3, 3, 3))
    upto = 1
    for f in range(bodies.shape[0]):
        upto = max(upto, bodies[f] + 1)
    for f in range(qpos.shape[0]):
        forward_upto(
            b_parent,
            b_pos,
            b_mat,
            b_jntadr,
            b_jntnum,
            j_type,
            j_qadr,
            j_pos,
            j_axis,
            j_q0,
            qpos[f],
            xpos,
            xmat,
            janchor,
            jaxis,
            jframe,
            scratch,
            upto,
        )
        out_pos[f] = xpos[bodies[f]]
        out_mat[f] = xmat[bodies[f]]
