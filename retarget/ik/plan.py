"""Flatten a `KinematicTree`, the effectors and the options into the arrays the kernels take.

`ModelArrays` and `Plan` are namedtuples of plain arrays (numba passes them by reference and
caches kernels typed on them). Nothing here runs per frame.

A run solves the same effectors on the same model five times or more (the clip, then its repair
passes), and a batch worker does so for every clip: `cached_model_arrays` and `cached_plan`
keep what depends only on (tree, effectors, options) and on each base body, per tree, so the
tables (about 17 ms of Python per solve on the bundled humanoid) are built once.
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from collections import OrderedDict, namedtuple
from collections.abc import Sequence
from typing import cast

import numpy as np

from ..conventions import quat_to_matrix
from ..errors import UnknownNameError, ValidationError
from ..mjcf import BALL, FREE, HINGE, SLIDE, KinematicTree
from .fk import forward
from .problem import Effector, Order, PriorityMode, SolverOptions
from .reroot import base_tables, dof_path

#: Stand-in for an unlimited range end (finite so that range arithmetic never makes inf - inf).
UNLIMITED = 1e9

#: The model, the effectors and the options as flat arrays (B bodies, J joints, E effectors; body 0
#: is the world; frames and quaternions as in `KinematicTree`).
#: b_parent (B,) int parent body (-1 for the world); b_pos (B, 3) body origin in the parent frame
#:   [m]; b_mat (B, 3, 3) body rotation in the parent frame; b_jntadr, b_jntnum (B,) int first joint
#:   and joint count of each body.
#: free_jnt: int index of the root free joint, -1 for a fixed base; free_body: int its body (0
#:   without one); free_sub (S,) int bodies that move with the free joint (its body's subtree).
#: j_type (J,) int FREE/BALL/SLIDE/HINGE; j_body (J,) int owning body; j_qadr (J,) int qpos address;
#:   j_axis (J, 3) axis in the body frame (unit); j_pos (J, 3) anchor in the body frame [m];
#:   j_q0 (J,) hinge/slide reference value qpos0 [rad or m] (0 for ball/free).
#: j_lo, j_hi (J,) the range the solver keeps to [rad or m]: the MJCF range, narrowed by the reach
#:   windows, +-UNLIMITED when unlimited (ball/free: +-UNLIMITED); the clip driver's bounded
#:   re-solve narrows them in place and restores them. j_mlo, j_mhi (J,): the MJCF range alone
#:   (no kernel reads them). j_limited (J,) bool.
#: j_twist_axis (J, 3) ball twist axis in the body frame (unit, towards the first child body);
#:   j_swing_max, j_twist_max, j_total_max (J,) ball swing / twist / total angle limits [rad], pi
#:   when unlimited. j_comfort (J,) comfort distance [m] (0: none): the joint rests while every
#:   effector it serves is closer to its target.
#: e_body (E,) int effector body; e_point (E, 3) effector point in the body frame [m]; e_weight (E,)
#:   relative weight; e_level (E,) int priority level, 0 first (all 0 for equal priorities);
#:   e_ow (E,) orientation weight (0: position only); e_tol (E,) position tolerance [m].
#: nlevels: int number of priority levels (>= 1).
ModelArrays = namedtuple(
    "ModelArrays",
    [
        "b_parent",
        "b_pos",
        "b_mat",
        "b_jntadr",
        "b_jntnum",
        "free_jnt",
        "free_body",
        "free_sub",
        "j_type",
        "j_body",
        "j_qadr",
        "j_axis",
        "j_pos",
        "j_q0",
        "j_lo",
        "j_hi",
        "j_mlo",
        "j_mhi",
        "j_limited",
        "j_twist_axis",
        "j_swing_max",
        "j_twist_max",
        "j_total_max",
        "j_comfort",
        "e_body",
        "e_point",
        "e_weight",
        "e_level",
        "e_ow",
        "e_tol",
        "nlevels",
    ],
)

#: Re-rooting tables for the S distinct base bodies of a clip (slot s solves with bases[s] fixed;
#: see `reroot.base_tables`; J joints, E effectors, L priority levels).
#: base_body (S,) int the base body of each slot. side (S, J) int +1 when the joint moves its child
#:   side, -1 when it lies between the base and the root and moves the root side.
#: moves (S, J, E) bool the joint physically moves the effector; infl (S, J, E) bool the joint may
#:   serve the effector (moves it and is within its link limit).
#: lev_order (S, L, J) int the joints a sweep updates for each level, in update order (first
#:   lev_len[s, l] entries valid); lev_len (S, L) int.
#: mdof (S, J, J) int the joints whose world axis/anchor joint j's update moves (first mdof_len[s, j]
#:   entries valid); mdof_len (S, J) int.
#: knee, hip (E,) int the knee-like hinge and the joint before it of each effector's chain for the
#:   two-bone initialisation, -1 when none (or two_bone_init is off).
Plan = namedtuple(
    "Plan",
    [
        "base_body",
        "side",
        "moves",
        "infl",
        "lev_order",
        "lev_len",
        "mdof",
        "mdof_len",
        "knee",
        "hip",
    ],
)


def _bone_axis(tree: KinematicTree, joint: int) -> np.ndarray:
    """Twist axis of a ball joint in its body frame: towards the first child body, else +z."""
    body = int(tree.jnt_body[joint])
    children = np.flatnonzero(tree.body_parent == body)
    for child in children:
        d = tree.body_pos[child] - tree.jnt_pos[joint]
        n = np.linalg.norm(d)
        if n > 1e-9:
            return d / n
    return np.array([0.0, 0.0, 1.0])


def model_arrays(tree: KinematicTree, effectors: Sequence[Effector], options: SolverOptions) -> ModelArrays:
    nj = len(tree.jnt_type)
    free = tree.root_free_joint()
    free_body = int(tree.jnt_body[free]) if free is not None else 0
    in_sub = tree.subtree_mask()
    free_sub = np.flatnonzero(in_sub[:, free_body]) if free is not None else np.zeros(0, dtype=np.int64)

    j_q0 = np.zeros(nj)
    lo = np.full(nj, -UNLIMITED)
    hi = np.full(nj, UNLIMITED)
    twist_axis = np.tile([0.0, 0.0, 1.0], (nj, 1))
    swing_max = np.full(nj, math.pi)
    twist_max = np.full(nj, math.pi)
    total_max = np.full(nj, math.pi)
    for j in range(nj):
        t = int(tree.jnt_type[j])
        adr = int(tree.jnt_qposadr[j])
        if t in (HINGE, SLIDE):
            j_q0[j] = tree.qpos0[adr]
            if tree.jnt_limited[j]:
                lo[j], hi[j] = tree.jnt_range[j]
        elif t == BALL:
            twist_axis[j] = _bone_axis(tree, j)
            if tree.jnt_limited[j]:
                limit = float(min(tree.jnt_range[j, 1], math.pi))
                swing_max[j] = twist_max[j] = total_max[j] = limit
    mlo, mhi = lo.copy(), hi.copy()

    def joint_index(name: str, kinds: tuple[int, ...], what: str) -> int:
        valid = [n for n, t in zip(tree.joint_names, tree.jnt_type) if int(t) in kinds]
        if name not in valid:
            raise UnknownNameError(f"{what} joint", name, valid)
        return tree.joint_names.index(name)

    # after SolverOptions.__post_init__ these mappings are sorted (name, value) pairs
    for name, (wlo, whi) in cast(tuple[tuple[str, tuple[float, float]], ...], options.reach_windows):
        j = joint_index(name, (HINGE, SLIDE), "reach-window (hinge/slide)")
        lo[j] = max(lo[j], wlo)
        hi[j] = min(hi[j], whi)
        if lo[j] > hi[j]:
            raise ValidationError(
                f"reach_windows[{name!r}]", f"overlapping the joint range {tree.jnt_range[j]}", repr((wlo, whi))
            )
    comfort = np.zeros(nj)
    for name, dist in cast(tuple[tuple[str, float], ...], options.comfort_regions):
        comfort[joint_index(name, (HINGE, SLIDE, BALL), "comfort-region")] = dist
    for name, limit in cast(tuple[tuple[str, float], ...], options.ball_twist_limits):
        twist_max[joint_index(name, (BALL,), "ball")] = min(limit, math.pi)

    priorities = sorted({int(e.priority) for e in effectors})
    if options.priority_mode is PriorityMode.EQUAL:
        level = np.zeros(len(effectors), dtype=np.int64)
    else:
        level = np.array([priorities.index(int(e.priority)) for e in effectors], dtype=np.int64)
    tol = np.array([options.tolerance if options.tolerance is not None else e.tolerance_m for e in effectors])
    return ModelArrays(
        b_parent=np.ascontiguousarray(tree.body_parent, dtype=np.int64),
        b_pos=np.ascontiguousarray(tree.body_pos, dtype=float),
        b_mat=np.ascontiguousarray(quat_to_matrix(tree.body_quat)),
        b_jntadr=np.ascontiguousarray(tree.body_jntadr, dtype=np.int64),
        b_jntnum=np.ascontiguousarray(tree.body_jntnum, dtype=np.int64),
        free_jnt=-1 if free is None else int(free),
        free_body=free_body,
        free_sub=np.ascontiguousarray(free_sub, dtype=np.int64),
        j_type=np.ascontiguousarray(tree.jnt_type, dtype=np.int64),
        j_body=np.ascontiguousarray(tree.jnt_body, dtype=np.int64),
        j_qadr=np.ascontiguousarray(tree.jnt_qposadr, dtype=np.int64),
        j_axis=np.ascontiguousarray(tree.jnt_axis, dtype=float),
        j_pos=np.ascontiguousarray(tree.jnt_pos, dtype=float),
        j_q0=j_q0,
        j_lo=lo,
        j_hi=hi,
        j_mlo=mlo,
        j_mhi=mhi,
        j_limited=np.ascontiguousarray(tree.jnt_limited, dtype=np.bool_),
        j_twist_axis=np.ascontiguousarray(twist_axis),
        j_swing_max=swing_max,
        j_twist_max=twist_max,
        j_total_max=total_max,
        j_comfort=comfort,
        e_body=np.array([tree.body(e.body) for e in effectors], dtype=np.int64),
        e_point=np.array([e.point for e in effectors], dtype=float).reshape(len(effectors), 3),
        e_weight=np.array([e.weight for e in effectors], dtype=float),
        e_level=level,
        e_ow=np.array([e.orientation_weight for e in effectors], dtype=float),
        e_tol=tol,
        nlevels=int(level.max()) + 1 if len(effectors) else 1,
    )


def _two_bone_pairs(tree: KinematicTree, m: ModelArrays, root: int) -> tuple[np.ndarray, np.ndarray]:
    """(knee, hip) joint per effector, or -1: the hinge whose bend sets the hip-to-effector distance.

    Found at the reference pose: among the hinges on the effector's chain from the root, the one
    whose perpendicular lever arms towards the preceding joint (the "hip") and towards the
    effector are both long and balanced (ratio >= 0.5), e.g. knees and elbows.
    """
    ne = len(m.e_body)
    knee = np.full(ne, -1, dtype=np.int64)
    hip = np.full(ne, -1, dtype=np.int64)
    nb, nj = tree.num_bodies, len(m.j_type)
    xpos, xmat = np.zeros((nb, 3)), np.zeros((nb, 3, 3))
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
        np.ascontiguousarray(tree.qpos0, dtype=float),
        xpos,
        xmat,
        np.zeros((nj, 3)),
        np.zeros((nj, 3)),
        np.zeros((nj, 3, 3)),
        np.zeros((3, 3, 3)),
    )
    for e in range(ne):
        chain = [j for j, s in dof_path(tree, root, int(m.e_body[e])) if s > 0]
        p_eff = xpos[m.e_body[e]] + xmat[m.e_body[e]] @ m.e_point[e]
        best: float | np.floating = 0.0
        for i in range(1, len(chain)):
            j = chain[i]
            if m.j_type[j] != HINGE or m.j_hi[j] - m.j_lo[j] < 1.5:
                continue
            first_of_body = next(k for k in range(i + 1) if m.j_body[chain[k]] == m.j_body[j])
            if first_of_body == 0:
                continue
            h_j = chain[first_of_body - 1]
            b, hb = int(m.j_body[j]), int(m.j_body[h_j])
            anchor = xpos[b] + xmat[b] @ m.j_pos[j]
            axis = xmat[b] @ m.j_axis[j]
            hip_point = xpos[hb] + xmat[hb] @ m.j_pos[h_j]
            lever_h = hip_point - anchor
            lever_p = p_eff - anchor
            perp_h = np.linalg.norm(lever_h - (lever_h @ axis) * axis)
            perp_p = np.linalg.norm(lever_p - (lever_p @ axis) * axis)
            longest = max(np.linalg.norm(lever_h), np.linalg.norm(lever_p))
            if longest < 1e-9 or min(perp_h, perp_p) < 0.5 * longest:
                continue
            if min(perp_h, perp_p) > best:
                best = min(perp_h, perp_p)
                knee[e], hip[e] = j, h_j
    return knee, hip


def build_plan(
    tree: KinematicTree, m: ModelArrays, effectors: Sequence[Effector], options: SolverOptions, bases: Sequence[int]
) -> Plan:
    """Per-base tables for the distinct base bodies `bases` (slot s <-> bases[s])."""
    nj = len(m.j_type)
    ne = len(m.e_body)
    ns = len(bases)
    nl = m.nlevels
    free_subtree = np.ones(tree.num_bodies, dtype=bool)
    if m.free_jnt >= 0:
        free_subtree[:] = False
        free_subtree[m.free_sub] = True
    link_limits = np.array([e.link_limit or 0 for e in effectors], dtype=np.int64)
    side = np.ones((ns, nj), dtype=np.int64)
    moves = np.zeros((ns, nj, ne), dtype=np.bool_)
    infl = np.zeros((ns, nj, ne), dtype=np.bool_)
    lev_order = np.zeros((ns, nl, nj), dtype=np.int64)
    lev_len = np.zeros((ns, nl), dtype=np.int64)
    mdof = np.zeros((ns, nj, nj), dtype=np.int64)
    mdof_len = np.zeros((ns, nj), dtype=np.int64)
    for s, base in enumerate(bases):
        t = base_tables(tree, int(base), m.e_body, link_limits, free_subtree)
        side[s], moves[s], infl[s] = t["side"], t["moves"], t["influence"]
        for j in range(nj):
            ks = np.flatnonzero(t["moved_joints"][j])
            mdof[s, j, : len(ks)] = ks
            mdof_len[s, j] = len(ks)
        for lvl in range(nl):
            effs = m.e_level == lvl
            joints = [j for j in range(nj) if m.j_type[j] != FREE and infl[s, j, effs].any()]
            # Backward: far from the base first (leaf to base); ties by joint index, distal first.
            joints.sort(key=lambda j: (t["depth"][j], j), reverse=options.order is Order.BACKWARD)
            lev_order[s, lvl, : len(joints)] = joints
            lev_len[s, lvl] = len(joints)
    root = m.free_body if m.free_jnt >= 0 else 0
    if options.two_bone_init and ne:
        knee, hip = _two_bone_pairs(tree, m, root)
    else:
        knee = np.full(ne, -1, dtype=np.int64)
        hip = np.full(ne, -1, dtype=np.int64)
    return Plan(
        base_body=np.asarray(bases, dtype=np.int64),
        side=side,
        moves=moves,
        infl=infl,
        lev_order=lev_order,
        lev_len=lev_len,
        mdof=mdof,
        mdof_len=mdof_len,
        knee=knee,
        hip=hip,
    )


def free_subtree_bodies(tree: KinematicTree) -> set[int]:
    free = tree.root_free_joint()
    if free is None:
        return set(range(tree.num_bodies))
    return {int(b) for b in tree.subtree(int(tree.jnt_body[free]))}


#: Per tree (weakly: a tree no longer used drops its entries), the tables of the last few
#: (effectors, options) keys: ModelArrays, two-bone pairs and per-base slot tables.
_CACHE: weakref.WeakKeyDictionary[KinematicTree, OrderedDict] = weakref.WeakKeyDictionary()
#: Distinct (effectors, options) keys kept per tree (a run uses one, a batch one per target map).
CACHE_KEYS = 8


def _entry(tree: KinematicTree, effectors: Sequence[Effector], options: SolverOptions) -> dict:
    per_tree = _CACHE.setdefault(tree, OrderedDict())
    key = (tuple(effectors), options)
    entry = per_tree.get(key)
    if entry is None:
        entry = per_tree[key] = {"slots": {}}
        while len(per_tree) > CACHE_KEYS:
            per_tree.popitem(last=False)
    else:
        per_tree.move_to_end(key)
    return entry


def cached_model_arrays(tree: KinematicTree, effectors: Sequence[Effector], options: SolverOptions) -> ModelArrays:
    """`model_arrays`, built once per (tree, effectors, options). The arrays are shared: a kernel
    that narrows j_lo / j_hi in place must be given copies (`solve.solve_step_limited` does)."""
    entry = _entry(tree, effectors, options)
    if "m" not in entry:
        entry["m"] = model_arrays(tree, effectors, options)
    return entry["m"]


def cached_plan(
    tree: KinematicTree, m: ModelArrays, effectors: Sequence[Effector], options: SolverOptions, bases: Sequence[int]
) -> Plan:
    """`build_plan` from per-base tables built once per (tree, effectors, options, base); `m` must
    be `cached_model_arrays(tree, effectors, options)`. Equal to `build_plan` array for array."""
    if not len(bases):
        return build_plan(tree, m, effectors, options, bases)
    entry = _entry(tree, effectors, options)
    slots = entry["slots"]
    for base in bases:
        if int(base) not in slots:
            slots[int(base)] = build_plan(tree, m, effectors, replace_two_bone(options), [int(base)])
    if "knee" not in entry:
        knee_hip = build_plan(tree, m, effectors, options, []) if options.two_bone_init else None
        entry["knee"] = (
            (knee_hip.knee, knee_hip.hip)
            if knee_hip is not None
            else (np.full(len(m.e_body), -1, dtype=np.int64), np.full(len(m.e_body), -1, dtype=np.int64))
        )
    parts = [slots[int(b)] for b in bases]
    knee, hip = entry["knee"]
    stacked = {name: np.concatenate([getattr(p, name) for p in parts]) for name in _SLOT_FIELDS}
    return Plan(base_body=np.asarray(bases, dtype=np.int64), knee=knee.copy(), hip=hip.copy(), **stacked)


_SLOT_FIELDS = ("side", "moves", "infl", "lev_order", "lev_len", "mdof", "mdof_len")


def replace_two_bone(options: SolverOptions) -> SolverOptions:
    """`options` without the two-bone pairs (the per-base tables do not depend on them)."""
    return dataclasses.replace(options, two_bone_init=False)
