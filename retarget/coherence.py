"""Temporal coherence of a run: a leading reference frame, isolated bad frames, pelvis conflicts,
and joint steps limited frame to frame."""

from __future__ import annotations

import numpy as np

from .effectors import is_in_subtree
from .ik import Effector, SolverOptions, solve, solve_step_limited
from .mjcf import KinematicTree, scalar_joint_columns
from .planting import place_bases
from .skeleton import Motion


#: A frame whose worst error exceeds both this [m] and OUTLIER_RATIO times its neighbours' is
#: solved again from the previous frame's solution (a poor start from the transfer).
OUTLIER_ERROR_M = 0.005
OUTLIER_RATIO = 2.0


def resolve_outliers(tree: KinematicTree, effectors: list[Effector], target_pos: np.ndarray, target_quat: np.ndarray,
                     active: np.ndarray, base_body: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray,
                     options: SolverOptions, solved, rounds: int = 2):
    """Re-solve isolated bad frames from their predecessor's solution; keep what is better.

    Every frame starts from its own rotation transfer, which is coherent but now and then lands
    the CCD in a poor minimum for one frame; its neighbour's solution is a start close to the
    answer. Returns an IKResult-like tuple with the improved frames replaced.
    """
    qpos, error = solved.qpos.copy(), solved.error_m.copy()
    oerr, iters, success = solved.orientation_error_rad.copy(), solved.iterations.copy(), solved.success.copy()
    for _ in range(rounds):
        worst = error.max(axis=1)
        around = np.maximum(np.r_[worst[1:2], worst[:-1]], np.r_[worst[1:], worst[-2:-1]])
        bad = np.flatnonzero((worst > OUTLIER_ERROR_M) & (worst > OUTLIER_RATIO * around))
        bad = bad[bad > 0]
        if bad.size == 0:
            break
        start = place_bases(tree, qpos[bad - 1], base_body[bad], base_pos[bad], base_quat[bad], np.arange(bad.size))
        again = solve(tree, effectors, target_pos[bad], target_quat[bad], active[bad], base_body[bad], start, options)
        better = again.error_m.max(axis=1) < worst[bad]
        keep = bad[better]
        qpos[keep], error[keep] = again.qpos[better], again.error_m[better]
        oerr[keep], iters[keep], success[keep] = again.orientation_error_rad[better], iters[keep] + again.iterations[better], again.success[better]
    return type(solved)(qpos, error, oerr, iters, success)


#: Per-frame joint-step limit (paper 10: clamp large angular displacements between updates):
#: at most this many radians per frame, nor faster than MAX_JOINT_SPEED_RAD_S (under the
#: validator's 40 rad/s), unless the source itself moves faster (`source_steps`); joints off the
#: legs may also move at most DEVIATION_SPEED_RAD_S faster than the source (an arm reaching a
#: goal need not swing, while legs must follow the planted feet).
MAX_JOINT_STEP_RAD = 0.3
MAX_JOINT_SPEED_RAD_S = 36.0
DEVIATION_SPEED_RAD_S = 12.0


def leg_bodies(tree: KinematicTree, foot_bodies: list[int]) -> set[int]:
    """Bodies on the paths from the root to each foot, and the feet's subtrees: their joints
    carry the planted feet."""
    legs: set[int] = set()
    for foot in foot_bodies:
        b = foot
        while b > 0:
            legs.add(b)
            b = int(tree.body_parent[b])
    legs |= {b for b in range(1, tree.num_bodies) if any(is_in_subtree(tree, f, b) for f in foot_bodies)}
    return legs


#: Euler-type hinge angles may turn faster than the joint's rotation does; a transfer step up to
#: this many times the source's largest joint turn in that frame counts as the source's motion.
SOURCE_STEP_FACTOR = 2.0


def source_steps(tree: KinematicTree, qpos_transfer: np.ndarray, motion: Motion) -> np.ndarray:
    """(F-1, C) step of each hinge/slide column that the source's own motion accounts for: the
    rotation transfer's step, but no more than SOURCE_STEP_FACTOR times the source's largest
    joint turn in that frame (a transfer that flips a decomposition branch while the source
    barely moves is not the source's motion)."""
    cols, _ = scalar_joint_columns(tree)
    transfer = np.abs(np.diff(qpos_transfer[:, cols], axis=0))
    return np.minimum(transfer, SOURCE_STEP_FACTOR * largest_joint_turns(motion)[:, None])


def largest_joint_turns(motion: Motion, joints: list[int] | None = None) -> np.ndarray:
    """(F-1,) largest local joint rotation between consecutive frames [rad] (of `joints` only
    when given)."""
    q = motion.local_rotations if joints is None else motion.local_rotations[:, joints]
    dots = np.abs(np.sum(q[1:] * q[:-1], axis=-1)).clip(0.0, 1.0)
    return 2.0 * np.arccos(dots).max(axis=1, initial=0.0)


def joint_step_allowance(source: np.ndarray, fps: float, upper: np.ndarray) -> np.ndarray:
    """(F-1, C) largest step each joint column may take per frame: MAX_JOINT_STEP_RAD (or
    MAX_JOINT_SPEED_RAD_S at low frame rates), or the source's own step (`source_steps`) where
    it moves faster. Upper-body columns (`upper`, (C,) bool) may in addition move away from the
    source's step by at most DEVIATION_SPEED_RAD_S."""
    limit = min(MAX_JOINT_STEP_RAD, MAX_JOINT_SPEED_RAD_S / fps)
    capped = np.where(upper, np.minimum(limit, source + DEVIATION_SPEED_RAD_S / fps), limit)
    return np.maximum(source, capped)


def limit_joint_steps(tree: KinematicTree, effectors: list[Effector], target_pos: np.ndarray, target_quat: np.ndarray,
                      active: np.ndarray, base_body: np.ndarray, qpos_init: np.ndarray, options: SolverOptions,
                      solved, source: np.ndarray, fps: float, foot_bodies: list[int]):
    """Spread joint jumps over frames (`solve_step_limited` with `joint_step_allowance`);
    source: (F-1, C) `source_steps`.

    A jump is CCD changing branch between two frames (a base switch, a goal leaving or entering
    reach, a redundant arm turning the other way); re-solving with every joint bounded near the
    previous frame lets the priorities decide what gives way for those frames.
    """
    _, joints = scalar_joint_columns(tree)
    legs = leg_bodies(tree, foot_bodies)
    upper = np.array([int(tree.jnt_body[j]) not in legs for j in joints], dtype=bool)
    allowed = joint_step_allowance(source, fps, upper)
    limited, _ = solve_step_limited(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, solved,
                                    allowed, options)
    return limited


#: Frame 0 is a reference pose, not motion, when some joint turns by more than this between
#: frames 0 and 1 while no later step of the clip comes near it.
REFERENCE_JUMP_RAD = 1.0
MOTION_STEP_RAD = 0.35


def leading_reference_frame(motion: Motion) -> bool:
    """True when frame 0 is a pose added before the motion (a T-pose), not part of it."""
    if motion.num_frames < 3:
        return False
    steps = largest_joint_turns(motion)
    return bool(steps[0] > REFERENCE_JUMP_RAD and np.percentile(steps[1:], 99.9) < MOTION_STEP_RAD)


def without_first_frame(motion: Motion) -> Motion:
    trans = None if motion.local_translations is None else motion.local_translations[1:]
    return Motion(skeleton=motion.skeleton, fps=motion.fps, root_translation=motion.root_translation[1:],
                  local_rotations=motion.local_rotations[1:], local_translations=trans)


#: Where the pelvis misses its goal by more than this [m] (the planted feet forbid it), the
#: pelvis goals around it are replaced by the smoothed path it did reach, and re-solved, so the
#: legs do not jump when the conflict ends (a base switch, a take-off).
PELVIS_CONFLICT_M = 0.01
#: Effectors whose goals move with an eased or shifted pelvis goal.
HUNG_FROM_TRUNK = ("head", "left_hand", "right_hand")
CONFLICT_WINDOW_S = 0.15
CONFLICT_SMOOTHING_S = 0.04


def ease_pelvis_conflicts(tree: KinematicTree, effectors: list[Effector], target_pos: np.ndarray,
                          target_quat: np.ndarray, active: np.ndarray, base_body: np.ndarray, qpos_init: np.ndarray,
                          options: SolverOptions, solved, fps: float):
    """Re-solve the frames around pelvis conflicts with eased pelvis goals (see above)."""
    from scipy.ndimage import binary_dilation, gaussian_filter1d

    from .mjcf import forward_kinematics as tree_fk

    names = [e.name for e in effectors]
    if "pelvis" not in names:
        return solved, target_pos
    k = names.index("pelvis")
    conflict = active[:, k] & (solved.error_m[:, k] > PELVIS_CONFLICT_M)
    if not conflict.any():
        return solved, target_pos
    window = binary_dilation(conflict, iterations=max(1, int(round(CONFLICT_WINDOW_S * fps))))
    reached, _ = tree_fk(tree, solved.qpos)
    path = gaussian_filter1d(reached[:, tree.body(effectors[k].body)], CONFLICT_SMOOTHING_S * fps, axis=0, mode="nearest")
    eased = target_pos.copy()
    eased[window, k] = path[window]
    # Head and hands hang from the trunk: they move with the eased pelvis goal, or their goals
    # (now at the head top and the palms, far from the trunk's joints) pull the trunk back to
    # where the planted feet forbid it and the body jumps at the base switch.
    for name in HUNG_FROM_TRUNK:
        if name in names:
            eased[window, names.index(name)] += path[window] - target_pos[window, k]
    frames = np.flatnonzero(window)
    again = solve(tree, effectors, eased[frames], target_quat[frames], active[frames], base_body[frames],
                  qpos_init[frames], options)
    return replace_frames(solved, frames, again), eased


def replace_frames(solved, frames: np.ndarray, again):
    """`solved` (an IKResult) with the given frames taken from `again`, solved for those frames."""
    fields = [np.array(a) for a in solved]
    for field, new in zip(fields, again):
        field[frames] = new
    return type(solved)(*fields)
