"""Support-foot planning: which body is the fixed base of each frame, and where planted feet stay.

While a foot is in contact it is re-rooted (paper 13): it becomes the fixed base of the solve,
held at ONE world pose for its whole contact phase, sole flat on the ground (z = 0) and turned
only about the vertical. In flight the pelvis (the model's free-joint body) is the base. In
double support the foot planted first stays the base and the other is held by the top-priority
effector. Swing-foot targets are blended into and out of the planted pose over a few frames so
that a change of base never pops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .contacts import contact_phases
from .ik.limits import swing_twist
from .mjcf import KinematicTree
from .mjcf import forward_kinematics as tree_fk
from .result import Support

#: A planted foot whose source drifts farther than this from the phase's mean so far [m], or
#: turns farther than MAX_TURN_RAD, is lifted for REPLANT_GAP_S and planted again (a pivot or a
#: shuffle becomes a short step instead of an impossible plant).
MAX_DRIFT_M = 0.06
MAX_TURN_RAD = np.radians(25.0)
REPLANT_GAP_S = 0.05


def split_drifting_phases(
    contacts: np.ndarray,
    foot_pos: np.ndarray,
    foot_yaw: np.ndarray,
    gap_frames: int,
    max_drift_m: float = MAX_DRIFT_M,
    max_turn_rad: float = MAX_TURN_RAD,
) -> np.ndarray:
    """Contacts (F, 2) with drifting phases split into plants separated by `gap_frames`, where
    the other foot is in contact over the gap (a foot lifts to step only while the other stands).

    foot_pos: (F, 2, 3) world [m]; foot_yaw: (F, 2) heading about the vertical [rad].
    A plant runs from its first frame `seg`; the first frame f whose foot is farther than
    `max_drift_m` from the plant's mean position over seg..f, or turned more than `max_turn_rad`
    from its circular mean heading, while the other foot stands over f..f+gap, starts the gap.
    """
    out = np.array(contacts, bool)
    gap_frames = max(int(gap_frames), 1)
    for foot in range(2):
        other_lifted = np.concatenate([[0], np.cumsum(~out[:, 1 - foot])])
        for start, end in contact_phases(out[:, foot]):
            seg = start
            while seg < end:
                frames = np.arange(seg, end)
                stops = np.minimum(end, frames + gap_frames)
                other_stands = other_lifted[stops] == other_lifted[frames]
                drifted = _drifted_since(
                    foot_pos[seg:end, foot, :2], foot_yaw[seg:end, foot], max_drift_m, max_turn_rad
                )
                split = np.flatnonzero(drifted & other_stands)
                if split.size == 0:
                    break
                f = int(frames[split[0]])
                stop = int(stops[split[0]])
                out[f:stop, foot] = False
                seg = stop
    return out


def _drift_and_turn(xy: np.ndarray, yaw: np.ndarray) -> tuple[float, float]:
    """How far the last of xy (N, 2) [m] is from their mean, and the last of yaw (N,) [rad] from
    their circular mean (the test of one frame, as `split_drifting_phases` defines it)."""
    mean_yaw = np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())
    turn = abs(np.angle(np.exp(1j * (yaw[-1] - mean_yaw))))
    return float(np.linalg.norm(xy[-1] - xy.mean(axis=0))), float(turn)


def _drifted_since(xy: np.ndarray, yaw: np.ndarray, max_drift_m: float, max_turn_rad: float) -> np.ndarray:
    """(N,) bool: frame i of a plant starting at frame 0 drifted or turned (`_drift_and_turn` of
    the frames 0..i over the limits), for every i at once from running sums.

    A running sum rounds differently from `mean`; frames within a bound of that rounding from a
    limit are decided by `_drift_and_turn` itself, so the answer is the frame-by-frame one.
    """
    count = np.arange(1, xy.shape[0] + 1)
    rel = xy - xy[0]  # running sums of small numbers round less
    drift = np.linalg.norm(rel - np.cumsum(rel, axis=0) / count[:, None], axis=1)
    mean_sin = np.cumsum(np.sin(yaw)) / count
    mean_cos = np.cumsum(np.cos(yaw)) / count
    turn = np.abs(np.angle(np.exp(1j * (yaw - np.arctan2(mean_sin, mean_cos)))))
    eps = np.finfo(float).eps
    # Worst case of recursive summation: n^2 eps of the largest term (far above typical rounding).
    rounding = 8.0 * count.astype(float) ** 2 * eps
    drift_bound = rounding * (np.abs(rel).max() + np.abs(xy).max() + 1.0)
    turn_bound = rounding / np.maximum(np.hypot(mean_sin, mean_cos), 1e-300) + 1e-12
    drifted = (drift > max_drift_m) | (turn > max_turn_rad)
    unsure = (np.abs(drift - max_drift_m) <= drift_bound) | (np.abs(turn - max_turn_rad) <= turn_bound)
    for i in np.flatnonzero(unsure):
        d, t = _drift_and_turn(xy[: i + 1], yaw[: i + 1])
        drifted[i] = d > max_drift_m or t > max_turn_rad
    return drifted


@dataclass(frozen=True, eq=False)
class SupportPlan:
    """Per-frame support of a clip.

    contacts: (F, 2) bool, the planted frames of each foot (the detected contacts, with drifting
        phases split, see `split_drifting_phases`).
    support: (F,) `Support` code.
    base_foot: (F,) 0 left / 1 right foot is the base, -1 when the pelvis is.
    planted_pos: (F, 2, 3) world pose of each foot body while planted [m] (NaN when not).
    planted_quat: (F, 2, 4) world (w,x,y,z) of each planted foot body (NaN when not).
    phases: per foot, the contact phases as (start, end_exclusive).
    """

    support: np.ndarray
    base_foot: np.ndarray
    planted_pos: np.ndarray
    planted_quat: np.ndarray
    phases: tuple[list[tuple[int, int]], list[tuple[int, int]]]
    contacts: np.ndarray


def _yaw(rotations: Rotation) -> np.ndarray:
    forward = rotations.apply([1.0, 0.0, 0.0])
    return np.arctan2(forward[:, 1], forward[:, 0])


def plan_support(
    contacts: np.ndarray,
    foot_pos: np.ndarray,
    foot_quat: np.ndarray,
    rest_height_m: np.ndarray | None = None,
    rest_quat: np.ndarray | None = None,
    replant_gap_frames: int = 0,
) -> SupportPlan:
    """Plan the base of every frame and the planted pose of every contact phase.

    contacts: (F, 2) bool, left/right foot in contact.
    foot_pos: (F, 2, 3) world positions the foot bodies would have without planting [m].
    foot_quat: (F, 2, 4) their world orientations (w,x,y,z).
    rest_height_m: (2,) height of each foot body above the floor with the sole flat [m].
    rest_quat: (2, 4) world orientation of each foot body with the sole flat (the rest pose).
    Without rest_height_m / rest_quat (a skeleton with no notion of a flat sole, e.g. a source
    cleaned on itself) a planted foot keeps its mean height and mean orientation of the phase.
    replant_gap_frames: > 0 splits drifting phases (`split_drifting_phases`) with gaps this long.
    """
    contacts = np.asarray(contacts, bool)
    if replant_gap_frames > 0:
        yaw = _yaw(Rotation.from_quat(foot_quat.reshape(-1, 4), scalar_first=True)).reshape(-1, 2)
        contacts = split_drifting_phases(contacts, foot_pos, yaw, replant_gap_frames)
    frames = contacts.shape[0]
    planted_pos = np.full((frames, 2, 3), np.nan)
    planted_quat = np.full((frames, 2, 4), np.nan)
    phase_start = np.full((frames, 2), -1)
    phases = (contact_phases(contacts[:, 0]), contact_phases(contacts[:, 1]))
    for foot in range(2):
        for start, end in phases[foot]:
            seen = Rotation.from_quat(foot_quat[start:end, foot], scalar_first=True)
            if rest_height_m is not None and rest_quat is not None:  # flat on the floor at rest height
                rest = Rotation.from_quat(rest_quat[foot], scalar_first=True)
                yaw = _yaw(seen * rest.inv())
                mean_yaw = np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())
                pose = Rotation.from_euler("z", mean_yaw) * rest
                height = rest_height_m[foot]
            else:
                pose = seen.mean()
                height = foot_pos[start:end, foot, 2].mean()
            planted_pos[start:end, foot, :2] = foot_pos[start:end, foot, :2].mean(axis=0)
            planted_pos[start:end, foot, 2] = height
            planted_quat[start:end, foot] = pose.as_quat(scalar_first=True)
            phase_start[start:end, foot] = start
    support = np.full(frames, int(Support.PELVIS))
    support[contacts[:, 0] & ~contacts[:, 1]] = Support.LEFT
    support[contacts[:, 1] & ~contacts[:, 0]] = Support.RIGHT
    support[contacts[:, 0] & contacts[:, 1]] = Support.BOTH
    base_foot = np.full(frames, -1)
    base_foot[support == Support.LEFT] = 0
    base_foot[support == Support.RIGHT] = 1
    both = support == Support.BOTH
    base_foot[both] = np.where(phase_start[both, 1] < phase_start[both, 0], 1, 0)
    return SupportPlan(support, base_foot, planted_pos, planted_quat, phases, contacts)


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _slerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(N, 4) rotations from (N, 4) a toward (N, 4) or (4,) b by weights (N,).

    What scipy's `Slerp` between the two at time w does (a * exp(w log(a^-1 b))), for all N at once.
    """
    if w.size == 0:
        return np.empty((0, 4))
    start = Rotation.from_quat(np.asarray(a, float).reshape(-1, 4), scalar_first=True)
    end = Rotation.from_quat(np.broadcast_to(b, (w.size, 4)), scalar_first=True)
    turn = (start.inv() * end).as_rotvec()
    return (start * Rotation.from_rotvec(turn * np.asarray(w, float)[:, None])).as_quat(scalar_first=True)


#: A toe edge shorter than this is one point (a capsule's end) [m]: the take-off turns about it.
EDGE_MIN_M = 1e-3


def _twist(anchor: np.ndarray, free: np.ndarray, axis_local: np.ndarray) -> np.ndarray:
    """(N, 4) `anchor` (4,) turned by the part of its rotation to each `free` (N, 4) that is
    about `axis_local` (3,), a direction in the anchor's body frame (the twist of
    anchor^-1 * free about the axis, `ik.limits.swing_twist`)."""
    axis = np.asarray(axis_local, float) / np.linalg.norm(axis_local)
    start = Rotation.from_quat(anchor, scalar_first=True)
    rel = (start.inv() * Rotation.from_quat(free, scalar_first=True)).as_quat(scalar_first=True)
    twist, swing = np.empty_like(rel), np.empty(4)
    for q, out in zip(rel, twist):
        swing_twist(q, axis, swing, out)
    return (start * Rotation.from_quat(twist, scalar_first=True)).as_quat(scalar_first=True)


def blend_toward_planted(
    target_pos: np.ndarray,
    target_quat: np.ndarray,
    plan: SupportPlan,
    foot: int,
    blend_frames: int,
    toe_local: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Swing-foot targets (F, 3), (F, 4) eased into each landing and out of each take-off.

    Inside a contact phase the target is the planted pose. The frame right after a take-off and
    the frame right before a landing keep the planted pose (a swing foot leaves and reaches the
    floor with no horizontal speed: it lifts before it travels; the swing clearance of
    `effectors.lift_above_floor` raises it); over the `blend_frames` beyond, the target eases
    (smoothstep) between the planted pose and the free target. Between two plants closer than
    two blend windows the foot steps from one planted pose to the next (lift, travel, land)
    instead of following the free target.

    toe_local: (3,) the sole's toe point, or (2, 3) the two ends of its toe edge, in the foot
    body frame [m]; when given, a take-off rolls over it: from the first frame after the plant
    the toe (edge) stays where it was planted while the foot turns toward its free orientation,
    about the edge only (its pitch) while the take-off blend holds it, then eases to the free
    target.
    """
    pos = np.array(target_pos, float)
    quat = np.array(target_quat, float)
    frames = pos.shape[0]
    phases = plan.phases[foot]
    for start, end in phases:
        pos[start:end] = plan.planted_pos[start:end, foot]
        quat[start:end] = plan.planted_quat[start:end, foot]
    window = max(int(blend_frames), 1)
    for n, (start, end) in enumerate(phases):
        anchor_pos, anchor_quat = plan.planted_pos[start, foot], plan.planted_quat[start, foot]
        previous = phases[n - 1][1] if n > 0 else -1
        stepped = n > 0 and start - previous <= 2 * window
        if stepped:
            gap = np.arange(previous, start)  # a step: from the previous plant to this one
            before_pos, before_quat = plan.planted_pos[previous - 1, foot], plan.planted_quat[previous - 1, foot]
            t = (gap - previous) / max(start - 1 - previous, 1) if gap.size > 1 else np.full(1, 0.5)
            w = _smoothstep(t)
            pos[gap] = (1.0 - w[:, None]) * before_pos + w[:, None] * anchor_pos
            quat[gap] = _slerp(np.tile(before_quat, (gap.size, 1)), anchor_quat, w)
        landing = np.arange(0) if stepped else np.arange(max(0, start - window - 1), start)
        following = phases[n + 1][0] if n + 1 < len(phases) else frames
        take_off_anchor = (plan.planted_pos[end - 1, foot], plan.planted_quat[end - 1, foot])
        # (the last plant's take-off eases too, cut at the clip's end: there is no next plant to step to)
        last = n + 1 == len(phases)
        take_off = (
            np.arange(end, min(frames, end + window + 1)) if last or following - end > 2 * window else np.arange(0)
        )
        for idx, edge, (a_pos, a_quat) in (
            (landing, start, (anchor_pos, anchor_quat)),
            (take_off, end - 1, take_off_anchor),
        ):
            if idx.size == 0:
                continue
            w = 1.0 - _smoothstep((np.abs(idx - edge) - 1) / window)
            if toe_local is not None and edge == end - 1:
                turn = 1.0 - _smoothstep(np.abs(idx - edge) / (window + 1))
                toe = np.asarray(toe_local, float).reshape(-1, 3)
                pivot = toe.mean(axis=0)
                if len(toe) == 2 and np.linalg.norm(toe[1] - toe[0]) > EDGE_MIN_M:
                    # While the foot leaves the floor it turns only about its toe edge, both
                    # ends of which stay down (a turn about one toe point swings the other end
                    # of the edge over the floor); it takes its free orientation as it lifts.
                    pitched = _slerp(
                        np.tile(a_quat, (idx.size, 1)), _twist(a_quat, quat[idx], toe[1] - toe[0]), 1.0 - turn
                    )
                    quat[idx] = _slerp(pitched, quat[idx], 1.0 - w)
                else:
                    quat[idx] = _slerp(quat[idx], a_quat, turn)
                held = a_pos + Rotation.from_quat(a_quat, scalar_first=True).apply(pivot)
                rolled = held - Rotation.from_quat(quat[idx], scalar_first=True).apply(pivot)
                pos[idx] = (1.0 - w[:, None]) * pos[idx] + w[:, None] * rolled
                continue
            pos[idx] = (1.0 - w[:, None]) * pos[idx] + w[:, None] * a_pos
            quat[idx] = _slerp(quat[idx], a_quat, w)
    return pos, quat


def place_bases(
    tree: KinematicTree,
    qpos: np.ndarray,
    base_body: np.ndarray,
    base_pos: np.ndarray,
    base_quat: np.ndarray,
    frames: np.ndarray,
) -> np.ndarray:
    """qpos with the free joint moved so that `base_body[f]` sits at (base_pos, base_quat)[f]."""
    joint = tree.root_free_joint()
    if joint is None or frames.size == 0:
        return qpos
    adr = tree.jnt_qposadr[joint]
    qpos = qpos.copy()
    xpos, xquat = tree_fk(tree, qpos[frames])
    idx = np.arange(frames.size)
    r_base = Rotation.from_quat(xquat[idx, base_body[frames]], scalar_first=True)
    r_goal = Rotation.from_quat(base_quat[frames], scalar_first=True)
    r_root = Rotation.from_quat(qpos[frames, adr + 3 : adr + 7], scalar_first=True)
    turn = r_goal * r_base.inv()
    root_pos = qpos[frames, adr : adr + 3]
    qpos[frames, adr : adr + 3] = base_pos[frames] + turn.apply(root_pos - xpos[idx, base_body[frames]])
    qpos[frames, adr + 3 : adr + 7] = (turn * r_root).as_quat(canonical=True, scalar_first=True)
    return qpos


#: While seating planted feet (`seat_planted_feet`), 1 rad of foot tilt weighs like 1 m of
#: position error: the leg turns the foot as far toward its planted orientation as it can.
SEAT_ORIENTATION_WEIGHT = 1.0
SEAT_TOLERANCE_M = 0.002


def seat_planted_feet(
    tree: KinematicTree,
    qpos: np.ndarray,
    pelvis: int,
    foot_bodies: list[int],
    leg_tops: list[int],
    plan: SupportPlan,
    options,
    position_first: bool = True,
) -> np.ndarray:
    """qpos (F, nq) whose legs reach toward each planted foot's pose with the pelvis where it is.

    A planted foot becomes the solve's fixed base (`place_bases`), so the whole body is placed
    relative to it: when the transferred leg leaves the foot turned away from its planted pose
    (a flat sole the source's ankle did not have), placing the base would turn the body by that
    much about the foot, and the solve would start with the pelvis far off. Bending the leg
    first (the pelvis the base, each planted foot a goal that only its leg moves) makes the
    foot's pose relative to the pelvis the one it will have; what the leg cannot reach (an ankle
    without roll) is left for the solve. leg_tops: per foot, the body whose joints are the top
    of its leg (the hip); pelvis: the body held where qpos puts it; options: the run's `SolverOptions`.
    """
    from .effectors import joints_between
    from .ik import Effector, solve

    planted = np.isfinite(plan.planted_pos[:, :, 0])
    if not planted.any():
        return qpos
    limits = [max(1, joints_between(tree, body, top)) for body, top in zip(foot_bodies, leg_tops)]
    names = [tree.body_names[body] for body in foot_bodies]
    if position_first:
        effectors = [
            Effector(f"seat_{k}", names[k], link_limit=limits[k], tolerance_m=SEAT_TOLERANCE_M) for k in range(2)
        ]
        effectors += [
            Effector(
                f"seat_level_{k}",
                names[k],
                orientation_weight=SEAT_ORIENTATION_WEIGHT,
                priority=1,
                link_limit=limits[k],
            )
            for k in range(2)
        ]
    else:
        effectors = [
            Effector(f"seat_level_{k}", names[k], orientation_weight=SEAT_ORIENTATION_WEIGHT, link_limit=limits[k])
            for k in range(2)
        ]
    pos = np.where(planted[..., None], plan.planted_pos, 0.0)
    quat = np.where(planted[..., None], plan.planted_quat, [1.0, 0.0, 0.0, 0.0])
    frames = np.flatnonzero(planted.any(axis=1))
    if position_first:
        pos, quat, planted = (np.concatenate([a, a], axis=1) for a in (pos, quat, planted))
    seated = solve(
        tree, effectors, pos[frames], quat[frames], planted[frames], np.full(frames.size, pelvis), qpos[frames], options
    )
    out = qpos.copy()
    out[frames] = seated.qpos
    return out


def reachable_plan(
    tree: KinematicTree,
    qpos: np.ndarray,
    pelvis: int,
    foot_bodies: list[int],
    leg_tops: list[int],
    plan: SupportPlan,
    soles: list,
    options,
) -> SupportPlan:
    """`plan` with each planted pose moved to the flattest one its leg reaches (see below).

    For an ankle that cannot both pitch and roll (`stages.contacts.ankle_can_level`: H1's pitch-only
    ankle, dm_control's humanoid_CMU) a flat sole at the source's foot position may not be a
    pose the leg can make with the pelvis where the source has it: H1's legs hang 40 cm apart,
    and a person's feet at 28 cm leave its feet rolled by the hip. Holding that unreachable flat
    foot as the solve's base would turn the whole body about it. Instead the legs are seated
    toward the flat planted poses (`seat_planted_feet`, where a tilt weighs
    SEAT_ORIENTATION_WEIGHT against the foot's position) and each phase plants the mean of the
    poses reached: as flat as the leg allows, the foot's lowest point (soles: `FootSole` per
    foot) on the floor z = 0.
    """
    from .effectors import sole_clearance

    seated = seat_planted_feet(tree, qpos, pelvis, foot_bodies, leg_tops, plan, options, position_first=False)
    xpos, xquat = tree_fk(tree, seated)
    planted_pos, planted_quat = plan.planted_pos.copy(), plan.planted_quat.copy()
    for foot in range(2):
        body = foot_bodies[foot]
        for start, end in plan.phases[foot]:
            pose = Rotation.from_quat(xquat[start:end, body], scalar_first=True).mean()
            quat = pose.as_quat(scalar_first=True)
            xy = xpos[start:end, body, :2].mean(axis=0)
            lowest = sole_clearance(np.zeros((1, 3)), quat[None], soles[foot])[0]
            planted_pos[start:end, foot] = [xy[0], xy[1], -lowest]
            planted_quat[start:end, foot] = quat
    return SupportPlan(plan.support, plan.base_foot, planted_pos, planted_quat, plan.phases, plan.contacts)


def steady_toes(tree: KinematicTree, qpos: np.ndarray, foot_bodies: list[int], plan: SupportPlan) -> np.ndarray:
    """qpos (F, nq) whose joints below each foot body (toes: humanoid_CMU's `ltoes`) keep their
    phase mean while the foot is planted: no effector moves them, so they would follow the
    source's toe from frame to frame and slide the toe over the floor under a planted foot."""
    from .effectors import is_in_subtree
    from .mjcf import HINGE, SLIDE

    out = qpos.copy()
    for foot, body in enumerate(foot_bodies):
        columns = [
            int(tree.jnt_qposadr[j])
            for j in range(len(tree.joint_names))
            if tree.jnt_type[j] in (HINGE, SLIDE)
            and int(tree.jnt_body[j]) != body
            and is_in_subtree(tree, body, int(tree.jnt_body[j]))
        ]
        for start, end in plan.phases[foot]:
            out[start:end, columns] = qpos[start:end, columns].mean(axis=0)
    return out


def ease_flight_bases(
    tree: KinematicTree,
    pelvis: int,
    base_body: np.ndarray,
    base_pos: np.ndarray,
    base_quat: np.ndarray,
    pelvis_pos: np.ndarray,
    solved_qpos: np.ndarray,
    blend_frames: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flight bases (F, 3), (F, 4) eased from where the stance solve left the pelvis, and the
    frames changed.

    In flight the pelvis is the base, held at its transferred pose (its position pelvis_pos
    (F, 3) world [m]); in stance a planted foot is, and the pelvis ends where the legs put it
    (off its goal when the feet do not let it reach). At a take-off the base would jump by that
    offset in one frame, and the legs, limited in how fast they may bend
    (`coherence.limit_joint_steps`), push the feet into the floor (a jump's first frames of
    flight). Over the `blend_frames` after a take-off the pelvis base keeps the last stance
    frame's position offset, fading out (smoothstep); its orientation stays the transferred one
    (carrying the stance's turn too twisted the legs of a dance whose feet leave the floor).
    solved_qpos: (F, nq) a solve with these bases; base_body: (F,) body index per frame.
    """
    flight = np.asarray(base_body) == pelvis
    if flight.all() or not flight.any():
        return base_pos, base_quat, np.zeros(0, np.int64)
    xpos, _ = tree_fk(tree, solved_qpos)
    pos = base_pos.copy()
    window = max(int(blend_frames), 1)
    changed: set[int] = set()
    for start, end in contact_phases(flight):
        # Take-offs only: before a landing the swing foot is eased onto its plant already, and
        # moving the base there pulls the landing foot off it.
        edge, inside = start - 1, np.arange(start, min(end, start + window))
        if edge >= 0:
            shift = xpos[edge, pelvis] - pelvis_pos[edge]
            w = 1.0 - _smoothstep((np.abs(inside - edge) - 1) / window)
            pos[inside] += w[:, None] * shift
            changed.update(int(f) for f in inside)
    return pos, base_quat, np.array(sorted(changed), np.int64)
