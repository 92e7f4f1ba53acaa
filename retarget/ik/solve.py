"""`solve`: validate a clip's IK problem, run the compiled CCD kernel, return an `IKResult`;
`solve_step_limited`: the same problem again where the solution jumps between frames."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import progress
from ..conventions import quat_to_matrix
from ..errors import SolverInputError, UnknownNameError
from ..mjcf import KinematicTree, scalar_joint_columns
from .fk import body_poses
from .kernel import Opts, limit_steps, make_state, solve_frames
from .plan import cached_model_arrays, cached_plan, free_subtree_bodies
from .problem import Bounce, Effector, IKResult, Order, PriorityMode, SolverOptions

_BOUNCE_CODE = {Bounce.NONE: 0, Bounce.BOUNCE: 1, Bounce.SMART: 2}
#: With a progress reporter listening (a terminal), long clips are solved in runs of this many
#: frames (about half a second each) and reported after each; the result is the same.
PROGRESS_CHUNK_FRAMES = 500


def _array(name: str, value, shape: tuple[int, ...], shape_text: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SolverInputError(name, f"a numeric array of shape {shape_text}", type(value).__name__) from None
    if arr.shape != shape:
        raise SolverInputError(name, f"shape {shape_text} = {shape}", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise SolverInputError(name, "finite values (no NaN or inf)", f"{arr[tuple(bad)]} at index {tuple(bad)}")
    return np.ascontiguousarray(arr)


def _opts(options: SolverOptions) -> Opts:
    return Opts(
        max_sweeps=int(options.max_sweeps),
        orientation_tolerance_rad=float(options.orientation_tolerance_rad),
        bounce=_BOUNCE_CODE[options.bounce],
        smart_threshold_rad=float(options.smart_threshold_rad),
        bias=float(options.bias),
        bias_feedback_m=float(options.bias_feedback_m),
        bias_min=float(options.bias_min),
        bias_max=float(options.bias_max),
        max_step_rad=float(options.max_step_rad),
        max_step_m=float(options.max_step_m),
        restarts=int(options.restarts),
        restart_spread=float(options.restart_spread),
        seed=int(options.seed),
        polish=bool(options.polish),
        polish_iterations=int(options.polish_iterations),
        polish_damping=float(options.polish_damping),
        two_bone_init=bool(options.two_bone_init),
        warm_start=bool(options.warm_start),
    )


def solve(
    tree: KinematicTree,
    effectors: Sequence[Effector],
    target_pos,
    target_quat=None,
    active=None,
    base_body=None,
    qpos_init=None,
    options: SolverOptions = SolverOptions(),
) -> IKResult:
    """Solve a clip's IK with CCD, frames in order.

    tree: the target model. effectors: E effectors (names unique).
    target_pos: (F, E, 3) world [m]. target_quat: (F, E, 4) world (w,x,y,z) body orientation
        targets, used by effectors with orientation_weight > 0; None = position only.
    active: (F, E) bool, False switches an effector off for a frame (default all on).
    base_body: (F,) body index per frame whose world pose is held at its pose in qpos_init[f]
        (e.g. a planted foot; paper 13). Default: the free joint's body (the model's root), or
        the world for a fixed-base model.
    qpos_init: (F, nq) per-frame initial pose (e.g. from rotation transfer); default qpos0. It
        always fixes the base pose of each frame. With options.warm_start (default) the other
        joints start from the previous frame's solution (frame 0 from qpos_init[0]); without,
        each frame starts from its own qpos_init[f].
    Returns IKResult with qpos (F, nq) in MuJoCo order whose free joint places the base where
    asked; joints are always inside their MJCF ranges (and reach windows).
    """
    p = _Problem(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, options)
    nf, ne, nq = p.targets.shape[0], p.targets.shape[1], tree.nq
    qout, err, oerr = np.zeros((nf, nq)), np.zeros((nf, ne)), np.zeros((nf, ne))
    iters, succ = np.zeros(nf, dtype=np.int64), np.zeros(nf, dtype=np.bool_)
    # Restarts seed by the frame's index within the call: only without them is a split exact.
    if progress.active() and nf > PROGRESS_CHUNK_FRAMES and options.restarts == 0:
        head, per_frame, tail = p.kernel_args[:5], p.kernel_args[5:11], p.kernel_args[11:]
        for a, b in progress.chunks("solving", nf, PROGRESS_CHUNK_FRAMES):
            qinit = p.qinit[a:b]
            if options.warm_start and a > 0:  # the chunk's first frame starts where the last ended
                qinit = qinit.copy()
                qinit[0] = qout[a - 1]
            solve_frames(
                *head,
                *(x[a:b] for x in per_frame),
                *tail,
                qinit,
                p.state,
                qout[a:b],
                err[a:b],
                oerr[a:b],
                iters[a:b],
                succ[a:b],
            )  # type: ignore[call-arg]  # numba Dispatcher stub
    else:
        solve_frames(*p.kernel_args, p.qinit, p.state, qout, err, oerr, iters, succ)
    return _checked(qout, err, oerr, iters, succ)


def solve_step_limited(
    tree: KinematicTree,
    effectors: Sequence[Effector],
    target_pos,
    target_quat,
    active,
    base_body,
    qpos_init,
    solved: IKResult,
    allowed,
    options: SolverOptions = SolverOptions(),
    kept=None,
) -> tuple[IKResult, int]:
    """`solved` (a `solve` of the same problem) with its joint jumps spread over frames.

    allowed: (F-1, C) [rad or m] the largest step of each hinge/slide joint, in joint order,
    from frame f to f+1. In frame order, every frame whose step from the (possibly re-solved)
    previous frame exceeds it is solved again, starting from its own pose moved within the
    allowance, with those joints bounded to the previous frame's value +- the allowance (as if
    reach windows), so priorities still decide what gives way. qpos_init gives the base poses,
    as in `solve`. kept: (E,) bool, effectors the bounds may not push farther from their goals
    than the frame's own pose had them (beyond their tolerance, by more than
    `kernel.KEPT_SLACK_M`): for those frames the joints moving them are freed, and if that is not
    enough those joints take the frame's own pose (their jump stays) and the others their bounded
    values (default: none kept). Returns the new result and how many frames were solved again.
    """
    p = _Problem(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, options)
    joints = scalar_joint_columns(tree)[1].astype(np.int64)
    nf = p.targets.shape[0]
    steps = _array("allowed", allowed, (max(nf - 1, 0), joints.size), "(F-1, hinge/slide joints)")
    if np.any(steps < 0):
        raise SolverInputError("allowed", "non-negative steps", f"minimum {steps.min()}")
    ne = p.targets.shape[1]
    keep = np.zeros(ne, np.bool_) if kept is None else _array("kept", kept, (ne,), "(E,) bool") != 0
    out = [np.array(a) for a in solved]
    if out[0].shape != (nf, tree.nq):
        raise SolverInputError("solved", f"an IKResult of {nf} frames of nq = {tree.nq}", f"qpos {out[0].shape}")
    out[3], out[4] = out[3].astype(np.int64), out[4].astype(np.bool_)
    # The kernel narrows the ranges in place (and restores them): it gets its own copies of the
    # shared model arrays.
    m = p.kernel_args[0]
    args = (m._replace(j_lo=m.j_lo.copy(), j_hi=m.j_hi.copy()), *p.kernel_args[1:])
    count = limit_steps(*args, joints, steps, keep, p.state, *out) if nf > 1 and joints.size else 0
    return _checked(*out), int(count)


def _checked(qout, err, oerr, iters, succ) -> IKResult:
    for arr in (qout, err, oerr):
        if not np.all(np.isfinite(arr)):  # defensive: the kernels are built never to produce NaN
            raise FloatingPointError("CCD kernel produced a non-finite value; please report this problem")
    return IKResult(qpos=qout, error_m=err, orientation_error_rad=oerr, iterations=iters, success=succ)


class _Problem:
    """A validated IK problem, as the compiled kernels take it."""

    def __init__(self, tree, effectors, target_pos, target_quat, active, base_body, qpos_init, options):
        effectors = list(effectors)
        if not effectors:
            raise SolverInputError("effectors", "at least one Effector", "none")
        names = [e.name for e in effectors]
        if len(set(names)) != len(names):
            raise SolverInputError("effectors", "unique names", repr(names))
        for e in effectors:
            if not isinstance(e, Effector):
                raise SolverInputError("effectors", "Effector instances", type(e).__name__)
            tree.body(e.body)  # UnknownNameError listing the bodies
        tp = np.asarray(target_pos, dtype=float) if not isinstance(target_pos, np.ndarray) else target_pos
        if tp.ndim != 3:
            raise SolverInputError("target_pos", "shape (F, E, 3)", f"shape {np.shape(tp)}")
        nf, ne = tp.shape[0], len(effectors)
        tp = _array("target_pos", tp, (nf, ne, 3), "(F, E, 3)")
        has_quat = target_quat is not None
        if has_quat:
            tq = _array("target_quat", target_quat, (nf, ne, 4), "(F, E, 4)")
            norms = np.linalg.norm(tq, axis=-1)
            if np.any(norms < 1e-9):
                bad = np.argwhere(norms < 1e-9)[0]
                raise SolverInputError("target_quat", "non-zero quaternions", f"zero at index {tuple(bad)}")
            tmats = np.ascontiguousarray(quat_to_matrix(tq / norms[..., None]))
        else:
            tmats = np.zeros((nf, ne, 3, 3))
        if active is None:
            act = np.ones((nf, ne), dtype=np.bool_)
        else:
            act = np.asarray(active)
            if act.shape != (nf, ne) or act.dtype != np.bool_:
                raise SolverInputError(
                    "active", f"bool array of shape (F, E) = {(nf, ne)}", f"{act.dtype} array of shape {act.shape}"
                )
            act = np.ascontiguousarray(act)
        nq = tree.nq
        if qpos_init is None:
            qinit = np.ascontiguousarray(np.tile(tree.qpos0, (nf, 1)), dtype=float)
        else:
            qinit = _array("qpos_init", qpos_init, (nf, nq), "(F, nq)")
        free = tree.root_free_joint()
        default_base = int(tree.jnt_body[free]) if free is not None else 0
        if base_body is None:
            bases = np.full(nf, default_base, dtype=np.int64)
        else:
            bases = np.asarray(base_body)
            if bases.shape != (nf,) or not np.issubdtype(bases.dtype, np.integer):
                raise SolverInputError(
                    "base_body", f"integer array of shape (F,) = ({nf},)", f"{bases.dtype} array of shape {bases.shape}"
                )
            movable = free_subtree_bodies(tree) if free is not None else {0}
            for b in np.unique(bases):
                if int(b) not in movable:
                    valid = [tree.body_names[i] for i in sorted(movable)]
                    raise UnknownNameError(
                        f"base body (index {int(b)})",
                        tree.body_names[int(b)] if 0 <= b < tree.num_bodies else str(int(b)),
                        valid,
                    )
        uniq = [int(b) for b in np.unique(bases)]
        slots = np.ascontiguousarray(np.searchsorted(uniq, bases), dtype=np.int64)

        m = cached_model_arrays(tree, effectors, options)
        pl = cached_plan(tree, m, effectors, options, uniq)
        base_pos = np.zeros((nf, 3))
        base_mat = np.zeros((nf, 3, 3))
        body_poses(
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
            qinit,
            bases,
            base_pos,
            base_mat,
        )

        guard = options.priority_mode is PriorityMode.ORDERED and m.nlevels > 1
        update_axes = options.order is Order.FORWARD or options.bounce is not Bounce.NONE or m.nlevels > 1
        self.targets, self.qinit = tp, qinit
        self.state = make_state(nq, tree.num_bodies, len(tree.jnt_type), ne)
        self.kernel_args = (
            m,
            pl,
            _opts(options),
            guard,
            update_axes,
            slots,
            base_pos,
            base_mat,
            tp,
            tmats,
            act,
            has_quat,
        )
