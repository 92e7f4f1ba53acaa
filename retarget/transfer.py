"""Rest-pose alignment and rotation transfer from a source clip onto a MuJoCo target's joints.

Alignment (computed once from the two rest poses and the joint maps). For every role mapped on
both sides, with source joint s and target body b:

    R_t(b, f) = R_s(s, f) @ A_b,    A_b = Rs0(s)^T @ D^T @ Rt0(b)

where Rs0 / Rt0 are the rest world rotations (source: identity local rotations or a given
reference frame; target: qpos0) and D is a rotation taking the source rest bone direction e_s
(s -> its mapped child joint) onto the target's e_t (b -> its mapped child body). Then the
target bone direction at frame f, R_t Rt0^T e_t = R_s Rs0^T e_s, equals the source's: a source
in A-pose drives a T-pose target to the same arm directions, not the same local rotations.

D fixes twist as well: the pelvis aligns its up direction exactly and its hip axis as well as
possible (two vectors), the chest its neck direction and shoulder axis; hips, knees, shoulders
and elbows use the bend plane of the limb when both rest poses have a bent knee / elbow; every
other bone takes the minimal rotation after the character's heading change (the yaw between the
two rest poses' hip axes), so a straight bone keeps the twist of the body as a whole. Where that
twist disagrees with the clip's own bend planes by more than 20 deg on average (a rest pose that
cannot show it, e.g. every bone along local X), the upper bone turns by that mean first. A mapped
role with no mapped child (head, wrist, toe) reuses its nearest mapped ancestor's D.

Transfer: target world rotations for mapped bodies as above; an unmapped target body with
joints takes a share of the rotation between its nearest mapped ancestor and its mapped
descendant (trunk roles first, then the nearest), by slerp of the world-frame rotation deltas
W = R Rt0^T at fraction i/n along the n jointed bodies of that chain (a target with lumbar and
chest bodies driven by a single source spine joint bends evenly); bodies with neither follow
their parent (identity joints). Bodies are then solved parent first, each against the rotation
its parent actually reached (after limits), so a parent's missing DoF is made up below it:
hinges via `retarget.hinges` (exact for orthogonal triplets, best fit with the bone direction
weighted for 1-2 hinges), a ball joint takes the local quaternion, then joint ranges clamp.
The free root takes the orientation of its body and the position that puts the target's hip
midpoint (or pelvis origin when the hips are not mapped) on the source's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .conventions import matrix_to_quat, quat_to_matrix
from .errors import InvariantError
from .hinges import compose, solve_hinge_angles
from .kinematics import forward_kinematics_matrices
from .mjcf import BALL, FREE, HINGE, KinematicTree
from .mjcf import forward_kinematics as tree_fk
from .rolepairs import TRUNK_ROLES, HasRoles, RolePairs, pair_roles, target_rest
from .skeleton import Motion, Skeleton

#: Per role, the child roles whose direction defines its bone, first mapped one wins.
CHILD_ROLES: dict[str, tuple[str, ...]] = {
    "pelvis": ("spine", "chest", "neck", "head"),
    "spine": ("chest", "neck", "head"),
    "chest": ("neck", "head"),
    "neck": ("head",),
}
for _side in ("left", "right"):
    CHILD_ROLES.update(
        {
            f"{_side}_hip": (f"{_side}_knee",),
            f"{_side}_knee": (f"{_side}_ankle",),
            f"{_side}_ankle": (f"{_side}_toe",),
            f"{_side}_collar": (f"{_side}_shoulder",),
            f"{_side}_shoulder": (f"{_side}_elbow",),
            f"{_side}_elbow": (f"{_side}_wrist",),
        }
    )

#: Bend planes (upper, middle, lower role) fixing the twist of the roles listed with them.
BEND_PLANES: dict[str, tuple[str, str, str]] = {}
for _side in ("left", "right"):
    for _role in (f"{_side}_hip", f"{_side}_knee"):
        BEND_PLANES[_role] = (f"{_side}_hip", f"{_side}_knee", f"{_side}_ankle")
    for _role in (f"{_side}_shoulder", f"{_side}_elbow"):
        BEND_PLANES[_role] = (f"{_side}_shoulder", f"{_side}_elbow", f"{_side}_wrist")

#: Lateral axes (left role, right role) used as the second direction of multi-child bones.
LATERAL_AXES: dict[str, tuple[tuple[str, str], ...]] = {
    "pelvis": (("left_hip", "right_hip"),),
    "chest": (("left_shoulder", "right_shoulder"), ("left_collar", "right_collar")),
}

#: A bend plane is used only when the limb is bent by more than this in both rest poses.
MIN_BEND_SIN = np.sin(np.radians(10.0))
MIN_BONE_M = 1e-6
#: A source bend plane is followed fully when within 60 deg of the transferred hinge axis
#: (cosine above this), less the further it turns, and not at all beyond 90 deg.
PLANE_AGREEMENT = 0.5
#: |cos| between a knee or elbow hinge and its upper bone up to which the bend plane sets the
#: twist frame by frame (square), and up to which it corrects the twist as a whole (6 deg off
#: square: MuJoCo's humanoid tilts its thighs by 1.4 deg); the correction applies when the
#: clip's bend planes disagree with the rest alignment's twist by more than the minimum.
SQUARE_HINGE_COS = 0.01
MAX_HINGE_TILT_COS = 0.1
MIN_TWIST_CORRECTION_RAD = np.radians(20.0)
#: Bent frames (weighted) needed before a limb's twist is taken from the clip's bend planes.
MIN_TWIST_EVIDENCE = 5.0


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > MIN_BONE_M else np.zeros(3)


def minimal_rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) smallest rotation taking unit u onto unit v (a half turn about a perpendicular
    axis when they are opposite)."""
    axis = np.cross(u, v)
    s, c = np.linalg.norm(axis), float(np.dot(u, v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(u, [0.0, 1.0, 0.0])
        return Rotation.from_rotvec(np.pi * _unit(perp)).as_matrix()
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c)).as_matrix()


def align_two(primary_src, primary_dst, secondary_src, secondary_dst) -> np.ndarray:
    """(3, 3) rotation taking primary_src exactly onto primary_dst and secondary_src as close to
    secondary_dst as that allows."""
    rot, _ = Rotation.align_vectors(
        np.stack([primary_dst, secondary_dst]), np.stack([primary_src, secondary_src]), weights=[np.inf, 1.0]
    )
    return rot.as_matrix()


@dataclass(frozen=True)
class RestAlignment:
    """Per mapped role, the offset rotation A with R_target_world = R_source_world @ A.

    source_names: joint names of the skeleton it was computed for.
    pairs: the roles mapped on both sides (source joint / target body indices).
    offsets: role -> (3, 3) A_b.
    deltas: role -> (3, 3) D, the rest-pose rotation from source onto target bone directions.
    heading: (3, 3) the yaw between the two rest poses (source -> target).
    anchor_roles: roles whose mean position anchors the root ("left_hip", "right_hip") or
        ("pelvis",).
    pelvis_from_anchor: (3,) target pelvis origin relative to its anchor, in the pelvis body
        frame [m].
    """

    source_names: tuple[str, ...]
    pairs: RolePairs
    offsets: dict[str, np.ndarray]
    deltas: dict[str, np.ndarray]
    heading: np.ndarray
    anchor_roles: tuple[str, ...]
    pelvis_from_anchor: np.ndarray


def source_rest_pose(
    skeleton: Skeleton, reference_rotations: np.ndarray | None = None, offsets: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """World positions (J, 3) [m] and rotations (J, 3, 3) of the source rest pose (root at the
    origin): identity local rotations, or the given (J, 4) local rotations of a reference frame."""
    j = skeleton.num_joints
    rot = (
        np.tile([1.0, 0.0, 0.0, 0.0], (1, j, 1))
        if reference_rotations is None
        else np.asarray(reference_rotations, dtype=float).reshape(1, j, 4)
    )
    trans = None if offsets is None else np.asarray(offsets, dtype=float)[None]
    pose = Motion(skeleton, 1.0, np.zeros((1, 3)), rot, trans)
    pos, mat = forward_kinematics_matrices(pose)
    return pos[0], mat[0]


def _heading(pairs: RolePairs, src_pos: np.ndarray, tgt_pos: np.ndarray) -> np.ndarray:
    for left, right in (
        ("left_hip", "right_hip"),
        ("left_shoulder", "right_shoulder"),
        ("left_collar", "right_collar"),
    ):
        if left in pairs.joint and right in pairs.joint:
            a = src_pos[pairs.joint[left]] - src_pos[pairs.joint[right]]
            b = tgt_pos[pairs.body[left]] - tgt_pos[pairs.body[right]]
            a[2] = b[2] = 0.0
            if np.linalg.norm(a) > MIN_BONE_M and np.linalg.norm(b) > MIN_BONE_M:
                return minimal_rotation(_unit(a), _unit(b))
    return np.eye(3)


def _bone(role: str, pairs: RolePairs, src_pos, tgt_pos) -> tuple[np.ndarray, np.ndarray] | None:
    for child in CHILD_ROLES.get(role, ()):
        if child in pairs.joint:
            es = _unit(src_pos[pairs.joint[child]] - src_pos[pairs.joint[role]])
            et = _unit(tgt_pos[pairs.body[child]] - tgt_pos[pairs.body[role]])
            if es.any() and et.any():
                return es, et
    return None


def _secondary(role: str, pairs: RolePairs, src_pos, tgt_pos, es, et):
    """A second (source, target) direction pair for `role`, or None."""

    def ortho(v, e):
        v = v - e * np.dot(v, e)
        return v if np.linalg.norm(v) > 1e-3 else None

    for left, right in LATERAL_AXES.get(role, ()):
        if left in pairs.joint and right in pairs.joint:
            a = ortho(_unit(src_pos[pairs.joint[left]] - src_pos[pairs.joint[right]]), es)
            b = ortho(_unit(tgt_pos[pairs.body[left]] - tgt_pos[pairs.body[right]]), et)
            if a is not None and b is not None:
                return a, b
    plane = BEND_PLANES.get(role)
    if plane and all(r in pairs.joint for r in plane):

        def normal(pos, idx):
            upper = _unit(pos[idx[1]] - pos[idx[0]])
            lower = _unit(pos[idx[2]] - pos[idx[1]])
            n = np.cross(upper, lower)
            return n if np.linalg.norm(n) > MIN_BEND_SIN else None

        a = normal(src_pos, [pairs.joint[r] for r in plane])
        b = normal(tgt_pos, [pairs.body[r] for r in plane])
        if a is not None and b is not None:
            a, b = ortho(_unit(a), es), ortho(_unit(b), et)
            if a is not None and b is not None:
                return a, b
    return None


def align_rest_poses(
    skeleton: Skeleton,
    source_map: HasRoles,
    tree: KinematicTree,
    target_map: HasRoles,
    reference_rotations: np.ndarray | None = None,
    offsets: np.ndarray | None = None,
) -> RestAlignment:
    """Offset rotations between the source rest pose and the target's qpos0.

    reference_rotations: optional (J, 4) local rotations of the frame that shows the source's
        rest pose (e.g. CMU frame 0's T-pose); None = identity local rotations (the OFFSETs).
    offsets: optional (J, 3) bone offsets [m] replacing the skeleton's (clips with per-frame
        offsets).
    """
    pairs = pair_roles(skeleton, source_map, tree, target_map)
    src_pos, src_rot = source_rest_pose(skeleton, reference_rotations, offsets)
    tgt_pos, tgt_rot = target_rest(tree)
    heading = _heading(pairs, src_pos, tgt_pos)
    deltas: dict[str, np.ndarray] = {}
    role_of = pairs.role_of_joint()
    for role, joint in pairs.joint.items():
        bone = _bone(role, pairs, src_pos, tgt_pos)
        if bone is None:
            up = next((role_of[a] for a in skeleton.ancestors(joint) if a in role_of), None)
            deltas[role] = deltas[up] if up is not None else heading
            continue
        es, et = bone
        second = _secondary(role, pairs, src_pos, tgt_pos, es, et)
        if second is not None:
            deltas[role] = align_two(es, et, *second)
        else:
            deltas[role] = minimal_rotation(heading @ es, et) @ heading
    offsets_by_role = {
        role: src_rot[pairs.joint[role]].T @ deltas[role].T @ tgt_rot[pairs.body[role]] for role in pairs.joint
    }
    anchor = ("left_hip", "right_hip") if {"left_hip", "right_hip"} <= set(pairs.joint) else ("pelvis",)
    pel = pairs.body["pelvis"]
    anchor_t = np.mean([tgt_pos[pairs.body[r]] for r in anchor], axis=0)
    pelvis_from_anchor = tgt_rot[pel].T @ (tgt_pos[pel] - anchor_t)
    for m in (*offsets_by_role.values(), *deltas.values(), heading, pelvis_from_anchor):
        m.flags.writeable = False
    return RestAlignment(skeleton.names, pairs, offsets_by_role, deltas, heading, anchor, pelvis_from_anchor)


def _slerp_world(a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
    """Rotations (F, 3, 3) a fraction of the way from a to b (world-frame deltas)."""
    rel = Rotation.from_matrix(b @ np.swapaxes(a, 1, 2)).as_rotvec()
    return Rotation.from_rotvec(fraction * rel).as_matrix() @ a


def _rotational(tree: KinematicTree, b: int) -> bool:
    types = tree.jnt_type[tree.body_jntadr[b] : tree.body_jntadr[b] + tree.body_jntnum[b]]
    return bool(np.any((types == HINGE) | (types == BALL) | (types == FREE)))


def _world_deltas(tree: KinematicTree, pairs: RolePairs, mapped: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """World-frame rotation deltas W (F, 3, 3) for every jointed body."""
    role_of_body = {b: r for r, b in pairs.body.items()}
    deltas = dict(mapped)
    for b in range(1, tree.num_bodies):
        if b in deltas or not _rotational(tree, b):
            continue
        chain_up = tree.ancestors(b)
        anc = next((a for a in chain_up if a in mapped), None)
        below = [d for d in mapped if b in tree.ancestors(d)]
        desc = None
        if below:

            def key(d, b=b):  # used at once, within this iteration
                return (0 if role_of_body.get(d) in TRUNK_ROLES else 1, tree.ancestors(d).index(b), d)

            desc = min(below, key=key)
        if anc is not None and desc is not None:
            path = [x for x in [desc, *tree.ancestors(desc)] if x != anc and anc in tree.ancestors(x)]
            jointed = [x for x in reversed(path) if _rotational(tree, x)]
            fraction = (jointed.index(b) + 1) / len(jointed)
            deltas[b] = _slerp_world(mapped[anc], mapped[desc], fraction)
        elif anc is not None:
            deltas[b] = mapped[anc]
        elif desc is not None:
            deltas[b] = mapped[desc]
        else:
            deltas[b] = mapped[pairs.body["pelvis"]]
    return deltas


def _joint_range(tree: KinematicTree, j: int) -> tuple[float, float]:
    """Angle range of hinge j relative to qpos0 [rad] (unbounded when not limited)."""
    if not tree.jnt_limited[j]:
        return -np.inf, np.inf
    ref = tree.qpos0[tree.jnt_qposadr[j]]
    return float(tree.jnt_range[j, 0] - ref), float(tree.jnt_range[j, 1] - ref)


def _solve_body(
    tree: KinematicTree, b: int, local: np.ndarray, qpos: np.ndarray, direction: np.ndarray | None
) -> np.ndarray:
    """Write body b's joint values for local rotations (F, 3, 3); return the rotation reached."""
    joints = list(range(tree.body_jntadr[b], tree.body_jntadr[b] + tree.body_jntnum[b]))
    balls = [j for j in joints if tree.jnt_type[j] == BALL]
    hinges = [j for j in joints if tree.jnt_type[j] == HINGE]
    if balls:
        # A ball takes the whole rotation; hinges sharing its body stay at qpos0 (rare in MJCF).
        j = balls[0]
        rotvec = Rotation.from_matrix(local).as_rotvec()
        if tree.jnt_limited[j] and tree.jnt_range[j, 1] > 0:
            angle = np.linalg.norm(rotvec, axis=1, keepdims=True)
            rotvec = rotvec * np.minimum(1.0, tree.jnt_range[j, 1] / np.maximum(angle, 1e-12))
        adr = tree.jnt_qposadr[j]
        qpos[:, adr : adr + 4] = Rotation.from_rotvec(rotvec).as_quat(scalar_first=True)
        return Rotation.from_rotvec(rotvec).as_matrix()
    if not hinges:
        return np.broadcast_to(np.eye(3), local.shape).copy()
    axes = tree.jnt_axis[hinges]
    bounds = np.array([_joint_range(tree, j) for j in hinges])
    lo, hi = bounds[:, 0], bounds[:, 1]
    finite_lo = np.where(np.isfinite(lo), lo, -np.pi)
    finite_hi = np.where(np.isfinite(hi), hi, np.pi)
    theta = solve_hinge_angles(axes, local, finite_lo, finite_hi, direction)
    theta = np.clip(theta, lo, hi)

    for i, j in enumerate(hinges):
        qpos[:, tree.jnt_qposadr[j]] = tree.qpos0[tree.jnt_qposadr[j]] + theta[:, i]
    return compose(axes / np.linalg.norm(axes, axis=1, keepdims=True), theta)


def transfer_rotations(
    motion: Motion,
    alignment: RestAlignment,
    tree: KinematicTree,
    source_world: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(F, nq) target qpos reproducing the source's bone directions (see module docstring).

    motion: the (scaled) source clip on the skeleton `alignment` was computed for.
    source_world: `forward_kinematics_matrices(motion)` when the caller has it already.
    """
    if motion.skeleton.names != alignment.source_names:
        raise InvariantError(
            "transfer_rotations motion",
            "the skeleton the alignment was computed for",
            f"joints {list(motion.skeleton.names)[:5]}...",
        )
    pairs = alignment.pairs
    src_pos, src_rot = forward_kinematics_matrices(motion) if source_world is None else source_world
    _, tgt_rot = target_rest(tree)
    frames = motion.num_frames
    mapped = {
        pairs.body[r]: src_rot[:, pairs.joint[r]] @ alignment.offsets[r] @ tgt_rot[pairs.body[r]].T for r in pairs.joint
    }
    _follow_bend_planes(tree, pairs, src_pos, mapped)
    deltas = _world_deltas(tree, pairs, mapped)
    directions = _bone_directions(tree, pairs, tgt_rot)

    qpos = np.tile(tree.qpos0, (frames, 1))
    reached = np.empty((frames, tree.num_bodies, 3, 3))
    reached[:, 0] = np.eye(3)
    body_rot = quat_to_matrix(tree.body_quat)
    root_body = None
    for b in range(1, tree.num_bodies):
        start = reached[:, tree.body_parent[b]] @ body_rot[b]
        types = tree.jnt_type[tree.body_jntadr[b] : tree.body_jntadr[b] + tree.body_jntnum[b]]
        if np.any(types == FREE):
            j = tree.body_jntadr[b] + int(np.flatnonzero(types == FREE)[0])
            adr = tree.jnt_qposadr[j]
            if root_body is None and b in deltas:
                root_body = b
                reached[:, b] = deltas[b] @ tgt_rot[b]
                qpos[:, adr + 3 : adr + 7] = matrix_to_quat(reached[:, b])
            else:
                q = tree.qpos0[adr + 3 : adr + 7]
                reached[:, b] = quat_to_matrix(q / np.linalg.norm(q))
            continue
        if b not in deltas:
            reached[:, b] = start
            continue
        desired = deltas[b] @ tgt_rot[b]
        local = np.swapaxes(start, 1, 2) @ desired
        reached[:, b] = start @ _solve_body(tree, b, local, qpos, directions.get(b))
    if root_body is not None:
        _place_root(tree, qpos, alignment, src_pos, root_body)
    return qpos


def _frames_from(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """(..., 3, 3) orthonormal frames with columns [primary, secondary', primary x secondary']."""
    e1 = primary / np.linalg.norm(primary, axis=-1, keepdims=True)
    e2 = secondary - e1 * np.sum(secondary * e1, axis=-1, keepdims=True)
    e2 = e2 / np.maximum(np.linalg.norm(e2, axis=-1, keepdims=True), 1e-12)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


def _follow_bend_planes(
    tree: KinematicTree, pairs: RolePairs, src_pos: np.ndarray, mapped: dict[int, np.ndarray]
) -> None:
    """Turn each upper limb body about its bone so that a single-hinge knee or elbow below it
    bends in the source's bend plane (a hinge cannot make up a twist its parent got wrong).

    Blended in by the source's bend angle (none below 5 deg, full above 20 deg), where the bend
    plane is defined; updates `mapped` (world deltas W) in place.
    """
    tgt_pos, tgt_rot = target_rest(tree)
    for upper, middle, lower in {v for v in BEND_PLANES.values()}:
        if not all(r in pairs.body for r in (upper, middle, lower)):
            continue
        bu, bm, bl = (pairs.body[r] for r in (upper, middle, lower))
        joints = range(tree.body_jntadr[bm], tree.body_jntadr[bm] + tree.body_jntnum[bm])
        hinges = [j for j in joints if tree.jnt_type[j] == HINGE]
        if len(hinges) != 1 or len(joints) != 1 or bu not in mapped:
            continue
        j = hinges[0]
        to_upper = tgt_rot[bu].T
        u = _unit(to_upper @ (tgt_pos[bm] - tgt_pos[bu]))
        l0 = _unit(to_upper @ (tgt_pos[bl] - tgt_pos[bm]))
        h = _unit(to_upper @ tgt_rot[bm] @ tree.jnt_axis[j])
        if not (u.any() and l0.any() and h.any()) or abs(np.dot(u, h)) > MAX_HINGE_TILT_COS:
            continue
        lo, hi = _joint_range(tree, j)
        mid = 0.5 * (max(lo, -np.pi) + min(hi, np.pi))
        bent = Rotation.from_rotvec(h * mid).as_matrix() @ l0
        sign = np.sign(np.dot(h, np.cross(u, bent)))
        if sign == 0:
            continue
        d_u = src_pos[:, pairs.joint[middle]] - src_pos[:, pairs.joint[upper]]
        d_l = src_pos[:, pairs.joint[lower]] - src_pos[:, pairs.joint[middle]]
        d_u, d_l = _unit_rows(d_u), _unit_rows(d_l)
        normal = np.cross(d_u, d_l)
        bend_sin = np.linalg.norm(normal, axis=1)
        weight = np.clip(
            (bend_sin - np.sin(np.radians(5.0))) / (np.sin(np.radians(20.0)) - np.sin(np.radians(5.0))), 0.0, 1.0
        )
        if not np.any(weight > 0):
            continue
        current = mapped[bu] @ tgt_rot[bu]
        # The rest poses fix the bone's twist only as well as they show it (a source whose
        # bones all lie along local X at rest does not): the clip's bent frames show it, so
        # the upper bone first turns by the mean twist between hinge axis and bend normal.
        twist = _mean_plane_twist(current @ h, sign * normal, d_u, weight)
        if abs(twist) > MIN_TWIST_CORRECTION_RAD:
            current = current @ Rotation.from_rotvec(u * twist).as_matrix()
        if abs(np.dot(u, h)) > SQUARE_HINGE_COS:  # a tilted hinge ties the plane to the twist only roughly
            mapped[bu] = current @ tgt_rot[bu].T
            continue
        # Where the limb is straight the plane is undefined (weight 0): keep the current one.
        secondary = np.where((bend_sin > 1e-6)[:, None], sign * normal, current @ h)
        # A source bend plane more than 90 deg from the hinge axis is the source limb bending
        # backwards (hyperextension, or noise of a nearly straight limb): a hinge cannot do
        # that, and following it would flip the upper bone's twist by half a turn.
        agreement = np.sum(_unit_rows(secondary) * (current @ h), axis=1)
        weight = weight * np.clip(agreement / PLANE_AGREEMENT, 0.0, 1.0)
        if not np.any(weight > 0):
            mapped[bu] = current @ tgt_rot[bu].T
            continue
        world_plane = _frames_from(d_u, secondary) @ _frames_from(u, h).T
        mapped[bu] = (
            _slerp_world(current, world_plane, 1.0)
            if np.all(weight == 1.0)
            else _slerp_per_frame(current, world_plane, weight)
        )
        mapped[bu] = mapped[bu] @ tgt_rot[bu].T


def _mean_plane_twist(axis: np.ndarray, normal: np.ndarray, bone: np.ndarray, weight: np.ndarray) -> float:
    """Weighted circular mean [rad] of the angle about the bone (F, 3) from the hinge axis to
    the bend normal (both (F, 3)); 0 when fewer than MIN_TWIST_EVIDENCE frames are bent."""
    if weight.sum() < MIN_TWIST_EVIDENCE:
        return 0.0
    a = axis - bone * np.sum(axis * bone, axis=1, keepdims=True)
    b = normal - bone * np.sum(normal * bone, axis=1, keepdims=True)
    sin = np.sum(np.cross(a, b) * bone, axis=1)
    cos = np.sum(a * b, axis=1)
    norm = np.maximum(np.hypot(sin, cos), 1e-12)
    return float(np.arctan2(np.sum(weight * sin / norm), np.sum(weight * cos / norm)))


def _unit_rows(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _slerp_per_frame(a: np.ndarray, b: np.ndarray, fraction: np.ndarray) -> np.ndarray:
    rel = Rotation.from_matrix(b @ np.swapaxes(a, 1, 2)).as_rotvec()
    return Rotation.from_rotvec(fraction[:, None] * rel).as_matrix() @ a


def _bone_directions(tree: KinematicTree, pairs: RolePairs, tgt_rot: np.ndarray) -> dict[int, np.ndarray]:
    """Unit bone directions in the body frame for mapped bodies with a mapped child."""
    tgt_pos, _ = target_rest(tree)
    out = {}
    for role, b in pairs.body.items():
        for child in CHILD_ROLES.get(role, ()):
            if child in pairs.body:
                d = _unit(tgt_pos[pairs.body[child]] - tgt_pos[b])
                if d.any():
                    out[b] = tgt_rot[b].T @ d
                    break
    return out


def _place_root(
    tree: KinematicTree, qpos: np.ndarray, alignment: RestAlignment, src_pos: np.ndarray, root_body: int
) -> None:
    adr = tree.jnt_qposadr[tree.body_jntadr[root_body]]
    qpos[:, adr : adr + 3] = 0.0
    pos, quat = tree_fk(tree, qpos)
    pel = alignment.pairs.body["pelvis"]
    anchor = np.mean([src_pos[:, alignment.pairs.joint[r]] for r in alignment.anchor_roles], axis=0)
    wanted = anchor + quat_to_matrix(quat[:, pel]) @ alignment.pelvis_from_anchor
    qpos[:, adr : adr + 3] = wanted - pos[:, pel]
