"""Limb-length scaling of a source clip so that its segments match a target's.

A *segment* runs from a mapped joint to the nearest mapped joint below it (hip -> knee,
knee -> ankle, ankle -> toe, shoulder -> elbow, elbow -> wrist, pelvis -> chest -> neck -> head,
pelvis -> hip, chest -> collar -> shoulder, ...). Every source bone on a segment's path, mapped
or not (CMU's LHipJoint, LowerBack, Spine1), is scaled by the same factor
``target length / source length``, lengths measured between joint (body) origins in the rest
poses; because all offsets along the path scale together, the distance between the two mapped
joints scales by that factor in every frame. Bones past the last mapped joint of a chain (toe
tips, fingers, the head's End Site) scale with the segment that ends where they hang. A mapped
joint at zero distance from its mapped parent (CMU's LeftShoulder sits on Spine1) is merged
into the next segment, so the combined segment still matches.

The root trajectory (and every bone above the pelvis) scales by the leg ratio, horizontally and
vertically, about the estimated ground; afterwards the clip is shifted vertically so that its
re-estimated ground is at z = 0, the target's floor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .contacts import estimate_ground_height
from .kinematics import joint_positions
from .mjcf import KinematicTree
from .rolepairs import TRUNK_ROLES, HasRoles, RolePairs, pair_roles, rest_offsets, rest_positions, target_rest
from .skeleton import Motion, Skeleton

#: Source segments shorter than this [m] are merged into the next one (their ratio is undefined).
MIN_SEGMENT_M = 1e-6

LEG_SEGMENTS = (
    ("left_hip", "left_knee"),
    ("left_knee", "left_ankle"),
    ("right_hip", "right_knee"),
    ("right_knee", "right_ankle"),
)
FOOT_ROLES = ("left_ankle", "right_ankle")


@dataclass(frozen=True)
class ScaledSource:
    """A source clip rescaled to a target's proportions.

    motion: the scaled clip (same joint names and rotations, scaled offsets and trajectory),
        ground at z = 0.
    bone_scale: (J,) factor applied to each joint's offset from its parent.
    segment_ratios: "roleA->roleB" -> target length / source length.
    segment_lengths_m: "roleA->roleB" -> (source, target) rest lengths [m].
    leg_ratio: target / source leg length (hip -> knee -> ankle, mean of both sides); scales the
        root trajectory.
    source_ground_height: ground height of the original clip [m].
    vertical_shift: metres added to the scaled trajectory so the ground lands on z = 0.
    """

    motion: Motion
    bone_scale: np.ndarray
    segment_ratios: dict[str, float] = field(default_factory=dict)
    segment_lengths_m: dict[str, tuple[float, float]] = field(default_factory=dict)
    leg_ratio: float = 1.0
    source_ground_height: float = 0.0
    vertical_shift: float = 0.0

    @property
    def ground_height(self) -> float:
        return 0.0


def foot_joints(skeleton: Skeleton, pairs: RolePairs) -> list[int]:
    """Joints of the feet (the subtrees of the mapped ankles), or every joint when none is mapped."""
    roots = [pairs.joint[r] for r in FOOT_ROLES if r in pairs.joint]
    if not roots:
        return list(range(skeleton.num_joints))
    out = []
    for j in range(skeleton.num_joints):
        if j in roots or any(a in roots for a in skeleton.ancestors(j)):
            out.append(j)
    return out


def clip_ground_height(motion: Motion, joints: list[int]) -> float:
    """Ground height [m] of `motion` from the given (foot) joints over all frames."""
    return estimate_ground_height(joint_positions(motion, joints))


def _segment_anchors(skel: Skeleton, rest: np.ndarray, pairs: RolePairs) -> dict[int, int]:
    """Mapped joint -> its segment's upper mapped joint, dropping zero-length segments."""
    mapped = set(pairs.joint.values())
    upper: dict[int, int] = {}
    for j in sorted(mapped):
        up = next((a for a in skel.ancestors(j) if a in mapped), None)
        if up is None:
            continue
        if np.linalg.norm(rest[j] - rest[up]) < MIN_SEGMENT_M:
            mapped.discard(j)
            continue
        upper[j] = up
    return upper


def _lower_anchor(skel: Skeleton, j: int, anchors: set[int], role_of: dict[int, str]) -> int | None:
    """The mapped joint a bone leads to: in j's subtree, trunk roles first, then nearest."""
    best, best_key = None, None
    for d in sorted(anchors):
        if d != j and j not in skel.ancestors(d):
            continue
        hops = 0 if d == j else skel.ancestors(d).index(j) + 1
        role = role_of.get(d, "")
        key = (0 if role in TRUNK_ROLES else 1, hops, d)
        if best_key is None or key < best_key:
            best, best_key = d, key
    return best


def scale_source(
    motion: Motion, source_map: HasRoles, target_tree: KinematicTree, target_map: HasRoles
) -> ScaledSource:
    """Scale `motion` so its mapped segment lengths equal `target_tree`'s rest lengths."""
    skel = motion.skeleton
    pairs = pair_roles(skel, source_map, target_tree, target_map)
    role_of = pairs.role_of_joint()
    rest = rest_positions(skel, rest_offsets(motion))
    body_pos, _ = target_rest(target_tree)
    upper = _segment_anchors(skel, rest, pairs)
    anchors = set(upper) | {pairs.joint["pelvis"]}

    ratio_into: dict[int, float] = {}
    ratios: dict[str, float] = {}
    lengths: dict[str, tuple[float, float]] = {}
    for d, a in upper.items():
        src = float(np.linalg.norm(rest[d] - rest[a]))
        tgt = float(np.linalg.norm(body_pos[pairs.body[role_of[d]]] - body_pos[pairs.body[role_of[a]]]))
        key = f"{role_of[a]}->{role_of[d]}"
        ratio_into[d] = tgt / src
        ratios[key] = tgt / src
        lengths[key] = (src, tgt)

    leg_ratio = _leg_ratio(lengths, ratios)
    pelvis = pairs.joint["pelvis"]
    root_path = {pelvis, *skel.ancestors(pelvis)}
    scale = np.ones(skel.num_joints)
    for j in range(skel.num_joints):
        if j in root_path or pelvis not in skel.ancestors(j):
            scale[j] = leg_ratio
            continue
        below = _lower_anchor(skel, j, anchors - {pelvis}, role_of)
        if below is not None and below in ratio_into:
            scale[j] = ratio_into[below]
            continue
        above = next(a for a in skel.ancestors(j) if a in anchors)
        scale[j] = ratio_into.get(above, leg_ratio)

    feet = foot_joints(skel, pairs)
    ground = clip_ground_height(motion, feet)
    new_skel = Skeleton(skel.names, skel.parents, skel.offsets * scale[:, None], skel.end_site)
    root = leg_ratio * (np.asarray(motion.root_translation) - np.array([0.0, 0.0, ground]))
    trans = None if motion.local_translations is None else motion.local_translations * scale[None, :, None]
    scaled = Motion(new_skel, motion.fps, root, motion.local_rotations, trans)
    shift = -clip_ground_height(scaled, feet)
    root[:, 2] += shift
    scaled = Motion(new_skel, motion.fps, root, motion.local_rotations, trans)
    scale.flags.writeable = False
    return ScaledSource(scaled, scale, ratios, lengths, leg_ratio, ground, shift)


def _leg_ratio(lengths: dict[str, tuple[float, float]], ratios: dict[str, float]) -> float:
    sides = []
    for side in ("left", "right"):
        keys = [f"{a}->{b}" for a, b in LEG_SEGMENTS if a.startswith(side) and f"{a}->{b}" in lengths]
        if keys:
            sides.append(sum(lengths[k][1] for k in keys) / sum(lengths[k][0] for k in keys))
    if sides:
        return float(np.mean(sides))
    return float(np.mean(list(ratios.values()))) if ratios else 1.0


def stance_height_offset(contacts: np.ndarray, ankle_z: np.ndarray, target_ankle_heights: np.ndarray) -> float:
    """Metres to add to a scaled clip so that its planted ankles stand as high above the floor
    as the target's ankles do at rest.

    Legs are scaled hip to ankle, but the ankle's height above the sole differs between
    skeletons (MuJoCo's humanoid stands on 3 cm of foot, a person on 8): without this the hips
    would ride that difference too high or too low and the legs could not bend as the source's.
    contacts: (F, 2) bool; ankle_z: (F, 2) source ankle heights [m]; target_ankle_heights: (2,) [m].
    0 when no foot is ever in contact.
    """
    offsets = [
        float(target_ankle_heights[k] - np.median(ankle_z[contacts[:, k], k])) for k in range(2) if contacts[:, k].any()
    ]
    return float(np.mean(offsets)) if offsets else 0.0
