"""Effectors of a run and their per-frame targets.

Feet (swing and planted), pelvis, head and hands sit at their role bodies' origins. Targets come
from the scaled source; head and hands hang from the target's own trunk; limb goals are kept
inside the limb's reach and swing feet above the floor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from .conventions import quat_to_matrix
from .ik import Effector
from .jointmap import SourceMap, TargetMap
from .mjcf import KinematicTree
from .planting import SupportPlan, blend_toward_planted
from .rolepairs import rest_offsets, rest_positions, target_rest
from .skeleton import Motion

if TYPE_CHECKING:
    from .options import RunOptions


def role_joint(motion: Motion, source_map: SourceMap, role: str) -> int:
    return motion.skeleton.index(source_map.roles[role])


def sole_body(tree: KinematicTree, target_map: TargetMap, role: str) -> int:
    """The body a foot stands on: the deepest link of the ankle role's joint chain (Apollo's
    `l_ankle_ie_link` -> `l_foot_link`, G1's ankle pitch -> roll link: the chain's first link is
    the role, its last carries the sole), else the role's body. Planting, the foot effectors
    and the foot measure all use it, so no ankle joint is left below a held foot."""
    body = tree.body(target_map.roles[role])
    deepest = body
    for name in target_map.joints.get(role, ()):
        if name not in tree.joint_names:
            continue
        owner = int(tree.jnt_body[tree.joint(name)])
        if is_in_subtree(tree, deepest, owner):
            deepest = owner
    return deepest


def foot_outlines(model: mujoco.MjModel, tree: KinematicTree, bodies: list[int]) -> list[np.ndarray]:
    """Per body, the corners (K, 3) of its subtree's geom bounding boxes in the body frame [m]."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    out = []
    for body in bodies:
        subtree = [int(b) for b in tree.subtree(body)]
        corners = [np.zeros((1, 3))]
        for g in np.flatnonzero(np.isin(model.geom_bodyid, subtree)):
            local = model.geom_aabb[g, :3] + model.geom_aabb[g, 3:] * signs
            world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
            corners.append((world - data.xpos[body]) @ data.xmat[body].reshape(3, 3))
        out.append(np.concatenate(corners))
    return out


@dataclass(frozen=True, eq=False)
class FootSole:
    """The collision shape of a foot as spheres in its body frame, exact for the lowest point of
    spheres, capsules and boxes: points (K, 3) [m] and radii (K,) [m] (a box's corners and any
    other geom's bounding-box corners have radius 0)."""

    points: np.ndarray
    radii: np.ndarray


def foot_soles(model: mujoco.MjModel, tree: KinematicTree, bodies: list[int]) -> list[FootSole]:
    """Per foot body, the spheres of its subtree's collision geoms (`foot_geometry`'s choice of
    geoms) at the rest pose, in the body frame: a sphere's centre, a capsule's two end centres
    (with their radius), a box's corners, a mesh's convex hull vertices, other geoms'
    bounding-box corners."""
    from .validation.foot_geometry import foot_collision_geoms

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    out = []
    for body in bodies:
        points, radii = [], []
        for g in foot_collision_geoms(model, body):
            gtype, size = int(model.geom_type[g]), model.geom_size[g]
            if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
                local, radius = np.zeros((1, 3)), size[0]
            elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
                local, radius = np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]]), size[0]
            elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
                local, radius = signs * size, 0.0
            elif gtype == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
                local, radius = mesh_hull_points(model, int(model.geom_dataid[g])), 0.0
            else:
                local, radius = model.geom_aabb[g, :3] + model.geom_aabb[g, 3:] * signs, 0.0
            world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
            points.append((world - data.xpos[body]) @ data.xmat[body].reshape(3, 3))
            radii.append(np.full(len(local), radius))
        out.append(FootSole(np.concatenate(points), np.concatenate(radii)))
    return out


def mesh_hull_points(model: mujoco.MjModel, mesh: int) -> np.ndarray:
    """(K, 3) vertices of a mesh's convex hull in its geom's frame [m]: the shape MuJoCo collides
    and measures (`mj_geomDistance`); a mesh's bounding box can reach centimetres below it."""
    from scipy.spatial import ConvexHull, QhullError

    start, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    vertices = np.asarray(model.mesh_vert[start : start + count], float)
    try:
        return vertices[ConvexHull(vertices).vertices]
    except (QhullError, ValueError):  # flat or degenerate: every vertex
        return vertices


def _sole(outline: np.ndarray | FootSole) -> FootSole:
    if isinstance(outline, FootSole):
        return outline
    return FootSole(np.asarray(outline, float), np.zeros(len(outline)))


def sole_heights(outlines: Sequence[np.ndarray | FootSole], rest_quat: np.ndarray) -> np.ndarray:
    """Height of each foot body above its lowest point in the rest orientation [m]."""
    return np.array(
        [-float(sole_clearance(np.zeros((1, 3)), q[None], outline)[0]) for outline, q in zip(outlines, rest_quat)]
    )


def sole_clearance(pos: np.ndarray, quat: np.ndarray, outline: np.ndarray | FootSole) -> np.ndarray:
    """(F,) height above z = 0 of the lowest point of a foot posed at (pos, quat) [m]; outline:
    corner points (K, 3) in the body frame, or a `FootSole`."""
    sole = _sole(outline)
    heights = np.einsum("fij,kj->fki", quat_to_matrix(quat), sole.points)[:, :, 2] - sole.radii
    return pos[:, 2] + heights.min(axis=1)


def lift_above_floor(
    pos: np.ndarray, quat: np.ndarray, outline: np.ndarray | FootSole, clearance: np.ndarray | float = 0.0
) -> np.ndarray:
    """Foot targets (F, 3) raised where the foot, posed at (pos, quat), would come closer than
    `clearance` ((F,) or scalar [m]) to the floor z = 0."""
    lowest = sole_clearance(pos, quat, outline)
    lifted = pos.copy()
    lifted[:, 2] += np.maximum(clearance - lowest, 0.0)
    return lifted


def is_in_subtree(tree: KinematicTree, root: int, body: int) -> bool:
    """`tree.is_ancestor(root, body)` (kept for `coherence`; new code calls the method)."""
    return tree.is_ancestor(root, body)


#: Effector, its role, and the roles it may hang from: the target's torso need not have the
#: source's shape (shoulders higher or wider), so hands and head keep the source's
#: shoulder->wrist and neck->head vectors (already scaled to the target's lengths) but hang them
#: from the target's own shoulder / neck in the transferred pose.
ANCHOR_LENGTH_TOLERANCE = 0.05
#: A planted foot keeps its sole flat: 1 rad of tilt weighs like 0.7 m of position error.
PLANTED_ORIENTATION_WEIGHT = 0.5
PLANTED_TOLERANCE_M = 5e-4
#: Limb goals are kept this far inside the limb's reach (see `clamp_reach`).
REACH_MARGIN = 0.995
REANCHORED = (
    ("head", "head", ("neck", "chest")),
    ("left_hand", "left_wrist", ("left_shoulder",)),
    ("right_hand", "right_wrist", ("right_shoulder",)),
)


def reanchored_target(
    src_pos: np.ndarray,
    body_pos: np.ndarray,
    src: Motion,
    source_map: SourceMap,
    tree: KinematicTree,
    target_map: TargetMap,
    role: str,
    anchors: tuple[str, ...],
) -> np.ndarray:
    """(F, 3) world target of `role`: source vector from the first shared anchor, hung on the target."""
    joint = role_joint(src, source_map, role)
    source_rest = rest_positions(src.skeleton, rest_offsets(src))
    target_rest_pos, _ = target_rest(tree)
    body = tree.body(target_map.roles[role])
    for anchor in anchors:
        if anchor not in source_map.roles or anchor not in target_map.roles:
            continue
        anchor_joint = role_joint(src, source_map, anchor)
        anchor_body = tree.body(target_map.roles[anchor])
        source_length = float(np.linalg.norm(source_rest[joint] - source_rest[anchor_joint]))
        target_length = float(np.linalg.norm(target_rest_pos[body] - target_rest_pos[anchor_body]))
        # Only an anchor whose span the scaling matched keeps the target reachable.
        if abs(source_length - target_length) <= ANCHOR_LENGTH_TOLERANCE * max(target_length, 1e-6):
            return body_pos[:, anchor_body] + (src_pos[:, joint] - src_pos[:, anchor_joint])
    return src_pos[:, joint]


def joints_between(tree: KinematicTree, body: int, top: int) -> int:
    """Joints on the bodies from `body` up to and including `top` (paper 6: a link limit)."""
    count = 0
    for b in tree.chain_to_world(body):  # the world carries no joints
        count += int(tree.body_jntnum[b])
        if b == top:
            return count
    return count


def build_effectors(tree: KinematicTree, target_map: TargetMap, options: RunOptions) -> list[Effector]:
    """Feet (at their sole bodies, `sole_body`), pelvis, head and hands at their role bodies'
    origins, prioritised per options.

    Link limits (paper 6) keep each limb's goal on its own limb: a swing foot moves only its
    leg (hip to ankle), a hand only its arm (shoulder to wrist), so that a swing foot never
    drags the pelvis, nor a hand the head; the pelvis and head move the trunk. The last two
    effectors hold a planted foot that is not the base (double support): they rank with the
    support foot and may move every joint back to the base, pelvis included.
    """
    rank = {group: i for i, group in enumerate(options.priorities)}
    roles = target_map.roles
    body = {role: tree.body(name) for role, name in roles.items()}
    soles = {side: sole_body(tree, target_map, f"{side}_ankle") for side in ("left", "right")}
    body.update({f"{side}_sole": b for side, b in soles.items()})

    def limb(end: str, top: str) -> int | None:
        return max(1, joints_between(tree, body[end], body[top])) if top in body else None

    planted = [
        Effector(
            f"{side}_foot_planted",
            tree.body_names[soles[side]],
            priority=rank["support_foot"],
            orientation_weight=PLANTED_ORIENTATION_WEIGHT,
            tolerance_m=PLANTED_TOLERANCE_M,
        )
        for side in ("left", "right")
    ]
    effectors = [
        *(
            Effector(
                f"{side}_foot",
                tree.body_names[soles[side]],
                priority=rank["swing_foot"],
                orientation_weight=options.foot_orientation_weight,
                link_limit=limb(f"{side}_sole", f"{side}_hip"),
            )
            for side in ("left", "right")
        ),
        Effector(
            "pelvis", roles["pelvis"], priority=rank["pelvis"], orientation_weight=options.pelvis_orientation_weight
        ),
    ]
    if options.upper_body:
        # Head and hands sit at their points (`TargetMap.points`): a role body's origin, a
        # sidecar's site, or a point on the link that carries them (no head or wrist body).
        points = target_map.points
        if "head" in points and tree.body(points["head"][0]) != body["pelvis"]:
            carrier, point = points["head"]
            effectors.append(
                Effector(
                    "head",
                    carrier,
                    point=point,
                    priority=rank["head"],
                    orientation_weight=options.limb_orientation_weight,
                )
            )
        for side in ("left", "right"):
            if f"{side}_hand" not in points or f"{side}_shoulder" not in body:
                continue
            carrier, point = points[f"{side}_hand"]
            top = max(1, joints_between(tree, tree.body(carrier), body[f"{side}_shoulder"]))
            effectors.append(
                Effector(
                    f"{side}_hand",
                    carrier,
                    point=point,
                    priority=rank["hands"],
                    link_limit=top,
                    orientation_weight=options.limb_orientation_weight,
                )
            )
    return effectors + planted


def _near(mask: np.ndarray, frames: int) -> np.ndarray:
    """(F,) bool: within `frames` frames of a True entry of `mask`."""
    idx = np.flatnonzero(mask)
    out = np.zeros(mask.shape, bool)
    for shift in range(-frames, frames + 1):
        out[np.clip(idx + shift, 0, mask.size - 1)] = True
    return out


def effector_targets(
    effectors: list[Effector],
    src: Motion,
    src_pos: np.ndarray,
    body_pos: np.ndarray,
    body_quat: np.ndarray,
    plan: SupportPlan,
    source_map: SourceMap,
    tree: KinematicTree,
    target_map: TargetMap,
    ankles: list[int],
    foot_bodies: list[int],
    blend_frames: int,
    outlines: Sequence[np.ndarray | FootSole],
    swing_clearance: np.ndarray | None = None,
    toe_points: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets (F, E, 3), orientations (F, E, 4) and the on/off mask (F, E) of every effector.

    Swing feet follow the scaled source's ankles (eased into landings), with the transferred
    foot orientation, and keep their lowest point at least `swing_clearance` ((F, 2) [m],
    default 0) above the floor wherever they are not planted, and roll over `toe_points`
    ((3,) a toe point or (2, 3) the ends of the toe edge per foot in the body frame, see
    `pelvis_path.sole_edge`) at take-off; a planted foot that is not the base is held at its planted pose; the
    pelvis follows the transferred pelvis (off in flight, when it is the base); head and hands
    follow the source, re-anchored on the target's trunk.
    """
    names = [e.name for e in effectors]
    frames = src.num_frames
    target_pos = np.zeros((frames, len(effectors), 3))
    target_quat = np.tile([1.0, 0, 0, 0], (frames, len(effectors), 1))
    active = np.ones((frames, len(effectors)), bool)
    for k, side in enumerate(("left", "right")):
        swing, held = names.index(f"{side}_foot"), names.index(f"{side}_foot_planted")
        swing_pos, target_quat[:, swing] = blend_toward_planted(
            src_pos[:, ankles[k]],
            body_quat[:, foot_bodies[k]],
            plan,
            k,
            blend_frames,
            None if toe_points is None else toe_points[k],
        )
        # A swing foot never dips into the floor (the target's foot may be longer than the actor's)
        # nor brushes it: off its plants it keeps its clearance.
        planted = np.isfinite(plan.planted_pos[:, k, 0])
        clearance = 0.0 if swing_clearance is None else np.where(planted, 0.0, swing_clearance[:, k])
        target_pos[:, swing] = lift_above_floor(swing_pos, target_quat[:, swing], outlines[k], clearance)
        target_pos[planted, held], target_quat[planted, held] = (
            plan.planted_pos[planted, k],
            plan.planted_quat[planted, k],
        )
        # Just after a take-off and before a landing the foot is near its plant, where the leg
        # alone may not reach (the pelvis followed the source): the held effector, which may
        # move the pelvis too, takes the swing target there.
        near = _near(planted, blend_frames) & ~planted & (plan.base_foot >= 0)  # (in flight only the leg moves)
        target_pos[near, held], target_quat[near, held] = target_pos[near, swing], target_quat[near, swing]
        active[:, swing] = ~planted & ~near
        active[:, held] = (planted & (plan.base_foot != k)) | near
    pelvis = names.index("pelvis")
    pelvis_body = tree.body(target_map.roles["pelvis"])
    target_pos[:, pelvis], target_quat[:, pelvis] = body_pos[:, pelvis_body], body_quat[:, pelvis_body]
    active[plan.base_foot < 0, pelvis] = False
    for name, role, anchors in REANCHORED:
        if name in names:
            k = names.index(name)
            carrier = tree.body(effectors[k].body)
            offset = np.einsum("fij,j->fi", quat_to_matrix(body_quat[:, carrier]), np.asarray(effectors[k].point))
            if role in target_map.roles and role in source_map.roles:
                # The source joint's target, carried to the point the way the transferred pose carries it.
                joint_target = reanchored_target(src_pos, body_pos, src, source_map, tree, target_map, role, anchors)
                at_role = body_pos[:, tree.body(target_map.roles[role])]
                target_pos[:, k] = joint_target + (body_pos[:, carrier] - at_role) + offset
            else:  # no body or no source joint for the role: the point where the transfer puts it
                target_pos[:, k] = body_pos[:, carrier] + offset
            target_quat[:, k] = body_quat[:, carrier]
    return target_pos, target_quat, active


def effector_points_world(
    tree: KinematicTree, effectors: list[Effector], xpos: np.ndarray, xquat: np.ndarray
) -> np.ndarray:
    """(F, E, 3) world position of every effector's point [m] for body poses (F, B, 3) / (F, B, 4)."""
    bodies = [tree.body(e.body) for e in effectors]
    points = np.array([e.point for e in effectors], float)
    return xpos[:, bodies] + np.einsum("feij,ej->fei", quat_to_matrix(xquat[:, bodies]), points)


LIMBS = (
    ("left_foot", ("left_hip", "left_knee", "left_ankle")),
    ("right_foot", ("right_hip", "right_knee", "right_ankle")),
    ("left_hand", ("left_shoulder", "left_elbow", "left_wrist")),
    ("right_hand", ("right_shoulder", "right_elbow", "right_wrist")),
)


def limb_reach(
    tree: KinematicTree, target_map: TargetMap, roles: tuple[str, str, str], windows: dict[str, tuple[float, float]]
) -> float:
    """Farthest root-to-end distance of a two-bone limb [m] when its middle joint may not
    straighten past its reach window (paper 10)."""
    rest, _ = target_rest(tree)
    top, mid, end = (tree.body(target_map.roles[r]) for r in roles)
    a = float(np.linalg.norm(rest[mid] - rest[top]))
    b = float(np.linalg.norm(rest[end] - rest[mid]))
    bend = 0.0
    for j in range(tree.body_jntadr[mid], tree.body_jntadr[mid] + tree.body_jntnum[mid]):
        lo, hi = windows.get(tree.joint_names[j], (-np.inf, np.inf))
        bend = max(bend, lo if lo > 0 else (-hi if hi < 0 else 0.0))
    return float(np.sqrt(a * a + b * b + 2.0 * a * b * np.cos(bend)))


def clamp_reach(targets: np.ndarray, anchors: np.ndarray, reach: float) -> np.ndarray:
    """Targets (F, 3) pulled in along the anchor->target line to at most `reach` [m] away."""
    offset = targets - anchors
    length = np.linalg.norm(offset, axis=1, keepdims=True)
    scale = np.minimum(1.0, reach / np.maximum(length, 1e-12))
    return anchors + offset * scale


def reported_effectors(
    effectors: list[Effector], error_m: np.ndarray, target_pos: np.ndarray, active: np.ndarray
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Effector names, errors (F, E') and targets (F, E', 3) with each foot's swing and planted
    effectors merged into one column (a base foot has error 0: it is held exactly)."""
    names = [e.name for e in effectors]
    keep = [i for i, n in enumerate(names) if not n.endswith("_planted")]
    errors = error_m[:, keep].copy()
    targets = target_pos[:, keep].copy()
    for side in ("left", "right"):
        out, held = keep.index(names.index(f"{side}_foot")), names.index(f"{side}_foot_planted")
        errors[active[:, held], out] = error_m[active[:, held], held]
        targets[active[:, held], out] = target_pos[active[:, held], held]
    return [names[i] for i in keep], errors, targets
