"""Target roles inferred from the model itself: its kinematic tree, its rest-pose geometry, its names.

A role names the body whose frame origin sits at an anatomical joint (see `retarget.jointmap`).
Robots and simple humanoids rarely name their bodies like a mocap rig (G1's hip is three links,
`left_hip_pitch_link -> left_hip_roll_link -> left_hip_yaw_link`; Berkeley Humanoid's is
`ll_hr -> ll_haa -> ll_hfe`), so the table is read from the structure first (rest pose at qpos0,
upright, Z up):

- Feet: the two bodies on different branches that own the lowest collision geoms. The pelvis is
  the body both legs hang from (their lowest common ancestor).
- Legs: the path from the pelvis to each foot. The hip is its first jointed link; the knee the
  one-hinge link with its axis across the limb that is farthest from both the hip and the sole
  (the longest two segments meet there); the ankle the link ending the longest segment below
  the knee; a toe a later jointed link lying ahead of the foot's middle.
- Trunk: from the pelvis up the child whose subtree reaches highest. Arms are the two side
  branches of the trunk, with joints, reaching farthest to each side; the chest is the trunk
  body they hang from, the spine the first jointed trunk link below it, the neck and head the
  jointed links above it (a head link is the one carrying the highest geom).
- Arms: the shoulder is the first jointed link of the branch (a first link named collar/clavicle,
  or without joints, is the collar); elbow and wrist as knee and ankle.
- A role's body is the FIRST link of its serial chain; its joints are all of the chain's joints
  (the links up to the next role).
- Sides: from names (`left`, `l_`, `lfemur`, ...) when both limbs of a pair say so, else from
  geometry: forward is where the feet extend beyond the ankles, left = up x forward.

Names still decide where they are explicit: a limb link named knee/elbow/shin/forearm takes that
role. Effectors without a body of their own become points on a body: the head top above the
topmost trunk link (from its geoms' extent), a hand at the far end of the last arm link.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import mujoco
import numpy as np

from ..errors import ModelError
from .names import split_name

#: |cos| between a hinge axis and its limb above which the hinge is a twist, not a knee/elbow.
TWIST_COS = 0.7
#: Two body origins closer than this share of the model height are at the same point.
SAME_POINT_FRACTION = 0.01

_KNEE_WORDS = {"knee", "shin", "calf", "tibia", "lowleg", "kfe", "shank"}
_ELBOW_WORDS = {"elbow", "forearm", "lowarm", "radius", "ulna", "el"}
_COLLAR_WORDS = {"collar", "clavicle", "clav", "scapula"}
_ANKLE_WORDS = {"ankle", "foot", "ank", "tarsal"}
_WRIST_WORDS = {"wrist", "hand", "palm", "carpal"}
_TOE_WORDS = {"toe", "toes", "ball"}
_NECK_WORDS = {"neck"}
_HEAD_WORDS = {"head", "skull"}


@dataclass(frozen=True)
class EffectorPoint:
    """A point an effector tracks: `point` (3,) in body `body`'s frame [m], and why."""

    body: str
    point: tuple[float, float, float]
    evidence: str


@dataclass(frozen=True)
class TargetRoles:
    """Roles of a target inferred from its model.

    roles: role -> body name (the first link of the role's chain).
    joints: role -> names of every joint of its chain. evidence: role -> how it was found.
    points: effector name ("head", "left_hand", "right_hand") -> point on a body.
    up, forward, left: (3,) world unit axes of the rest pose.
    height_m: rest-pose height (lowest to highest geom point) [m].
    """

    roles: Mapping[str, str]
    joints: Mapping[str, tuple[str, ...]]
    evidence: Mapping[str, str]
    points: Mapping[str, EffectorPoint] = field(default_factory=dict)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    forward: tuple[float, float, float] = (1.0, 0.0, 0.0)
    left: tuple[float, float, float] = (0.0, 1.0, 0.0)
    height_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("roles", "joints", "evidence", "points"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))


class _Model:
    """The rest pose of a compiled model, with the tree queries inference needs."""

    def __init__(self, model: mujoco.MjModel):
        self.m = model
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        self.xpos = np.array(data.xpos)
        self.xmat = np.array(data.xmat).reshape(-1, 3, 3)
        self.names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(model.nbody)]
        self.jnames = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(model.njnt)]
        self.parent = np.array(model.body_parentid)
        self.children: dict[int, list[int]] = {}
        for b in range(1, model.nbody):
            self.children.setdefault(int(self.parent[b]), []).append(b)
        self.words = [split_name(n) for n in self.names]
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        collide = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        self.corners: dict[int, np.ndarray] = {}
        for use_all in (False, True):
            for g in range(model.ngeom):
                b = int(model.geom_bodyid[g])
                if b == 0 or model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
                    continue
                if not use_all and not collide[g]:
                    continue
                if use_all and b in self.corners and self._collision_owner(b, collide):
                    continue
                local = model.geom_aabb[g, :3] + model.geom_aabb[g, 3:] * signs
                world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
                self.corners[b] = np.concatenate([self.corners.get(b, np.zeros((0, 3))), world])
        if not self.corners:
            raise ModelError("the model has no geoms: its feet and height cannot be found")
        every = np.concatenate(list(self.corners.values()))
        self.low, self.high = every.min(axis=0), every.max(axis=0)

    def _collision_owner(self, body: int, collide: np.ndarray) -> bool:
        return bool(np.any(collide[self.m.geom_bodyid == body]))

    def hinges(self, b: int) -> list[int]:
        return list(range(self.m.body_jntadr[b], self.m.body_jntadr[b] + self.m.body_jntnum[b]))

    def jointed(self, b: int) -> bool:
        return int(self.m.body_jntnum[b]) > 0 and not any(
            self.m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE for j in self.hinges(b)
        )

    def ancestors(self, b: int) -> list[int]:
        out = []
        while b > 0:
            out.append(b)
            b = int(self.parent[b])
        return out

    def subtree(self, root: int) -> list[int]:
        out, todo = [], [root]
        while todo:
            b = todo.pop()
            out.append(b)
            todo += self.children.get(b, [])
        return out

    def points(self, bodies) -> np.ndarray:
        found = [self.corners[b] for b in bodies if b in self.corners]
        return np.concatenate(found) if found else np.zeros((0, 3))

    def path(self, top: int, bottom: int) -> list[int]:
        """Bodies from just below `top` down to `bottom`, top first."""
        chain = []
        b = bottom
        while b != top and b > 0:
            chain.append(b)
            b = int(self.parent[b])
        return chain[::-1]

    def hinge_axis(self, b: int) -> np.ndarray | None:
        """World axis of the body's single hinge, None for 0 or several joints."""
        joints = self.hinges(b)
        if len(joints) != 1 or self.m.jnt_type[joints[0]] != mujoco.mjtJoint.mjJNT_HINGE:
            return None
        return self.xmat[b] @ self.m.jnt_axis[joints[0]]

    def has_word(self, b: int, words: set[str]) -> bool:
        return any(w in words for w in self.words[b].words)


def _feet(mm: _Model) -> tuple[int, int]:
    """Bodies of the two lowest collision geoms on different branches (left/right not yet known)."""
    height = mm.high[2] - mm.low[2]
    lowest = sorted(mm.corners, key=lambda b: mm.corners[b][:, 2].min())
    first = lowest[0]
    for b in lowest[1:]:
        if b not in mm.ancestors(first) and first not in mm.ancestors(b):
            if mm.corners[b][:, 2].min() - mm.corners[first][:, 2].min() > 0.25 * height:
                break
            return first, b
    raise ModelError("no feet found: the lowest geoms of the rest pose do not lie on two separate legs")


def _lca(mm: _Model, a: int, b: int) -> int:
    up = mm.ancestors(a)
    for x in mm.ancestors(b):
        if x in up:
            return x
    return 0


def _farthest_from_both(
    mm: _Model, links: list[int], start: np.ndarray, end: np.ndarray, words: set[str]
) -> int | None:
    """The middle joint of a limb (knee, elbow): a link named so, else the one-hinge link whose
    hinge lies across the limb and whose origin is farthest from both ends."""
    named = [b for b in links if mm.has_word(b, words)]
    if named:
        return named[0]
    direction = end - start
    direction = direction / max(np.linalg.norm(direction), 1e-9)
    best, score = None, 0.0
    for b in links:
        axis = mm.hinge_axis(b)
        if axis is None or abs(float(np.dot(axis, direction))) > TWIST_COS:
            continue
        here = float(min(np.linalg.norm(mm.xpos[b] - start), np.linalg.norm(end - mm.xpos[b])))
        if here > score:
            best, score = b, here
    return best


def _after_longest(mm: _Model, links: list[int], start: int) -> int | None:
    """The link that ends the longest segment between consecutive origins after `start`."""
    after = links[links.index(start) + 1 :]
    if not after:
        return None
    previous = [start] + after[:-1]
    lengths = [np.linalg.norm(mm.xpos[b] - mm.xpos[p]) for b, p in zip(after, previous)]
    return after[int(np.argmax(lengths))]


@dataclass
class _Builder:
    mm: _Model
    roles: dict = field(default_factory=dict)
    evidence: dict = field(default_factory=dict)
    starts: dict = field(default_factory=dict)  # role -> index of its first link in its limb

    def put(self, role: str, body: int, why: str) -> None:
        self.roles[role] = body
        self.evidence[role] = why


def _limb(
    b: _Builder,
    side: str,
    links: list[int],
    end: np.ndarray,
    parts: tuple[str, str, str],
    middle_words: set[str],
    last_words: set[str],
    first_words: set[str] | None = None,
) -> dict[str, list[int]]:
    """Roles of one limb (hip/knee/ankle or shoulder/elbow/wrist); returns role -> chain links."""
    mm = b.mm
    jointed = [x for x in links if mm.jointed(x)]
    if not jointed:
        return {}
    chains: dict[str, list[int]] = {}
    first_part, middle_part, last_part = parts
    collar = []
    if first_words is not None:  # arms: a collar link before the shoulder
        lead = links[: links.index(jointed[0])]
        named = [x for x in jointed if mm.has_word(x, first_words)]
        if named:
            collar = links[: links.index(named[-1]) + 1]
            jointed = [x for x in jointed if links.index(x) > links.index(named[-1])]
        elif lead:
            collar = lead
        if collar:
            b.put(
                f"{side}_collar",
                collar[0],
                "named " + mm.names[collar[0]] if named else "link between the trunk and the first arm joint",
            )
            chains[f"{side}_collar"] = collar
    if not jointed:
        return chains
    top = jointed[0]
    candidates = [x for x in links if links.index(x) > links.index(top)]
    middle = _farthest_from_both(mm, candidates, mm.xpos[top], end, middle_words)
    b.put(f"{side}_{first_part}", top, f"first jointed link of the {side} {'leg' if first_part == 'hip' else 'arm'}")
    if middle is None:
        chains[f"{side}_{first_part}"] = links[links.index(top) :]
        return chains
    why = (
        ("named " + mm.names[middle])
        if mm.has_word(middle, middle_words)
        else "hinge across the limb farthest from both its ends"
    )
    b.put(f"{side}_{middle_part}", middle, why)
    chains[f"{side}_{first_part}"] = links[links.index(top) : links.index(middle)]
    fork = next(
        (
            x
            for x in links[links.index(middle) :]
            if len([c for c in mm.children.get(x, []) if any(mm.jointed(y) for y in mm.subtree(c))]) > 1
        ),
        None,
    )
    reach = links[: links.index(fork) + 1] if fork is not None else links
    named_last = [x for x in reach[reach.index(middle) + 1 :] if mm.has_word(x, last_words)]
    last = named_last[0] if named_last else _after_longest(mm, reach, middle)
    if last is None:
        chains[f"{side}_{middle_part}"] = links[links.index(middle) :]
        return chains
    b.put(
        f"{side}_{last_part}",
        last,
        f"named {mm.names[last]}" if named_last else f"link ending the longest segment below the {middle_part}",
    )
    chains[f"{side}_{middle_part}"] = links[links.index(middle) : links.index(last)]
    chains[f"{side}_{last_part}"] = reach[reach.index(last) :]  # up to the palm, not down a finger
    return chains


def _toe(b: _Builder, side: str, chains: dict, forward: np.ndarray) -> None:
    mm = b.mm
    ankle_chain = chains.get(f"{side}_ankle", [])
    if len(ankle_chain) < 2:
        return
    foot = mm.points(ankle_chain)
    ahead = foot @ forward
    middle = 0.5 * (ahead.min() + ahead.max())
    for x in ankle_chain[1:]:
        named = mm.has_word(x, _TOE_WORDS)
        if mm.jointed(x) and (named or mm.xpos[x] @ forward > middle):
            b.put(f"{side}_toe", x, f"named {mm.names[x]}" if named else "jointed foot link ahead of the foot's middle")
            k = ankle_chain.index(x)
            chains[f"{side}_toe"], chains[f"{side}_ankle"] = ankle_chain[k:], ankle_chain[:k]
            return


def _side_from_names(mm: _Model, a: int, b: int, links_a: list[int], links_b: list[int]) -> tuple[int, int] | None:
    def vote(links):
        sides = [mm.words[x].side for x in links if mm.words[x].side]
        return max(set(sides), key=sides.count) if sides else None

    sa, sb = vote(links_a), vote(links_b)
    if sa and sb and sa != sb:
        return (a, b) if sa == "left" else (b, a)
    return None


def infer_target_roles(model: mujoco.MjModel) -> TargetRoles:
    """Roles, their joints and evidence, and effector points of an upright model (Z up)."""
    mm = _Model(model)
    b = _Builder(mm)
    foot_a, foot_b = _feet(mm)
    pelvis = _lca(mm, foot_a, foot_b)
    if pelvis <= 0:
        raise ModelError("the two feet hang from no common body")
    b.put("pelvis", pelvis, "body both legs hang from")
    legs = {foot_a: mm.path(pelvis, foot_a), foot_b: mm.path(pelvis, foot_b)}

    # Sides: names when the two legs disagree, else geometry (toes point forward).
    up = np.array([0.0, 0.0, 1.0])
    across = mm.xpos[foot_a] - mm.xpos[foot_b]
    across[2] = 0.0
    across /= max(np.linalg.norm(across), 1e-9)
    fwd = np.cross(across, up)  # forward if foot_a is the left foot
    ext = np.concatenate([mm.points(mm.subtree(legs[f][-1])) for f in (foot_a, foot_b)])
    ankle_mean = 0.5 * (mm.xpos[foot_a] + mm.xpos[foot_b])
    reach = (ext - ankle_mean) @ fwd
    a_is_left_geo = reach.max() > -reach.min()
    named = _side_from_names(mm, foot_a, foot_b, legs[foot_a], legs[foot_b])
    if named is not None:
        left_foot, right_foot = named
        side_how = "names"
    else:
        left_foot, right_foot = (foot_a, foot_b) if a_is_left_geo else (foot_b, foot_a)
        side_how = "geometry (toes point forward)"
    left_axis = mm.xpos[left_foot] - mm.xpos[right_foot]
    left_axis[2] = 0.0
    left_axis /= max(np.linalg.norm(left_axis), 1e-9)
    forward = np.cross(left_axis, up)

    chains: dict[str, list[int]] = {}
    for side, foot in (("left", left_foot), ("right", right_foot)):
        links = legs[foot]
        sole = mm.points(mm.subtree(links[-1]) if links else [foot])
        end = np.array([*mm.xpos[foot][:2], sole[:, 2].min()]) if len(sole) else mm.xpos[foot]
        found = _limb(b, side, links, end, ("hip", "knee", "ankle"), _KNEE_WORDS, _ANKLE_WORDS)
        chains.update(found)
        _toe(b, side, chains, forward)
        for role in (f"{side}_hip", f"{side}_knee", f"{side}_ankle", f"{side}_toe"):
            if role in b.evidence:
                b.evidence[role] += f"; side from {side_how}"

    leg_bodies = {x for f in legs for x in legs[f]}
    trunk = _trunk(mm, pelvis, leg_bodies)
    arms = _arms(mm, trunk, leg_bodies, left_axis)
    arm_roots = []
    for side, (attach, links) in arms.items():
        arm_roots.append(attach)
        far = mm.points(mm.subtree(links[-1]))
        shoulder = mm.xpos[links[0]]
        end = far[np.argmax(np.linalg.norm(far - shoulder, axis=1))] if len(far) else mm.xpos[links[-1]]
        chains.update(
            _limb(b, side, links, end, ("shoulder", "elbow", "wrist"), _ELBOW_WORDS, _WRIST_WORDS, _COLLAR_WORDS)
        )
    _trunk_roles(b, trunk, pelvis, arms, chains)
    points = _effector_points(b, trunk, arms, chains)

    names = mm.names
    joints = {
        role: tuple(mm.jnames[j] for x in chains.get(role, [body]) for j in mm.hinges(x))
        for role, body in b.roles.items()
    }
    if "pelvis" in b.roles:
        joints["pelvis"] = tuple(mm.jnames[j] for j in mm.hinges(pelvis))
    order = ("pelvis", "spine", "chest", "neck", "head") + tuple(
        f"{s}_{p}"
        for s in ("left", "right")
        for p in ("hip", "knee", "ankle", "toe", "collar", "shoulder", "elbow", "wrist")
    )
    roles = {r: names[b.roles[r]] for r in order if r in b.roles}
    return TargetRoles(
        roles=roles,
        joints={r: joints[r] for r in roles},
        evidence={r: b.evidence[r] for r in roles},
        points=points,
        up=tuple(up),
        forward=_triple(forward),
        left=_triple(left_axis),
        height_m=float(mm.high[2] - mm.low[2]),
    )


def _trunk(mm: _Model, pelvis: int, leg_bodies: set[int]) -> list[int]:
    """Bodies from the pelvis to the one carrying the highest geom outside the legs, pelvis first
    (through their common ancestor: a model rooted at its torso hangs the pelvis below it)."""
    upper = [x for x in mm.corners if x not in leg_bodies and x != pelvis]
    if not upper:
        return [pelvis]
    top = max(upper, key=lambda x: mm.corners[x][:, 2].max())
    if mm.corners.get(pelvis) is not None and mm.corners[pelvis][:, 2].max() >= mm.corners[top][:, 2].max():
        return [pelvis]
    meet = _lca(mm, pelvis, top)
    rising = mm.ancestors(pelvis)
    rising = rising[: rising.index(meet) + 1] if meet in rising else rising
    return rising + mm.path(meet, top)


def _arms(
    mm: _Model, trunk: list[int], leg_bodies: set[int], left_axis: np.ndarray
) -> dict[str, tuple[int, list[int]]]:
    """Per side, (trunk body the arm hangs from, links from the trunk out to the hand): the side
    branches with joints reaching farthest to that side; each ends at the link reaching
    farthest from where the branch starts."""
    centre = mm.xpos[trunk[0]]
    best: dict[str, tuple[float, int, list[int]]] = {}
    for t in trunk:
        for c in mm.children.get(t, []):
            if c in trunk or c in leg_bodies:
                continue
            subtree = mm.subtree(c)
            if not any(mm.jointed(x) for x in subtree):
                continue
            pts = mm.points(subtree)
            if not len(pts):
                continue
            lateral = (pts - centre) @ left_axis
            for side, sign in (("left", 1.0), ("right", -1.0)):
                reach = float((sign * lateral).max())
                if reach > 0 and (side not in best or reach > best[side][0]):
                    owners = [x for x in subtree if x in mm.corners]
                    tip = max(owners, key=lambda x: np.linalg.norm(mm.corners[x] - mm.xpos[c], axis=1).max())
                    best[side] = (reach, t, mm.path(t, tip))
    if set(best) != {"left", "right"} or best["left"][2][0] == best["right"][2][0]:
        return {}
    return {side: (t, links) for side, (_, t, links) in best.items()}


def _trunk_roles(b: _Builder, trunk: list[int], pelvis: int, arms: dict, chains: dict) -> None:
    mm = b.mm
    height = float(mm.high[2] - mm.low[2])
    jointed = [x for x in trunk[1:] if mm.jointed(x)]
    attach = [t for t, _ in arms.values()]
    chest_at = max((trunk.index(t) for t in attach), default=None)
    below = [x for x in jointed if chest_at is None or trunk.index(x) <= chest_at]
    above = [x for x in jointed if chest_at is not None and trunk.index(x) > chest_at]
    if chest_at is not None and trunk[chest_at] != pelvis:
        # A serial chain of one-hinge links at the waist is one role: its first link.
        chest = trunk[chest_at]
        serial = [x for x in below if len(mm.hinges(x)) == 1]

        def at_same_point(a: int, c: int) -> bool:
            return float(np.linalg.norm(mm.xpos[a] - mm.xpos[c])) < SAME_POINT_FRACTION * height

        at_pelvis = bool(below) and at_same_point(below[0], pelvis)
        if below and len(serial) == len(below) and at_pelvis:
            # A waist chain starting at the pelvis origin maps no role: a role there would make
            # the source's lower back scale to zero length (and fold its torso and head onto the
            # hips); unmapped, the waist takes its share of the pelvis -> shoulders rotation.
            pass
        elif below and len(serial) == len(below):
            # A robot waist (yaw, roll, pitch links at the lumbar) is the spine role; the chest
            # (arms) rides on its last link. Mapped as the chest, the source's pelvis -> chest
            # span would scale to the waist's few centimetres and fold the source's torso.
            b.put("spine", below[0], "first link of the one-hinge waist chain below the arms")
            chains["spine"] = trunk[trunk.index(below[0]) : chest_at + 1]
        else:
            b.put("chest", chest, "trunk body the arms hang from")
            chains["chest"] = [chest]
            # A spine link at the pelvis origin has no bone direction to align (humanoid_CMU's
            # lowerback sits on its root): the next one up is the spine.
            lower = [x for x in below if x != chest and not at_same_point(x, pelvis)]
            if lower:
                b.put("spine", lower[0], "first jointed trunk link below the chest, away from the pelvis")
                chains["spine"] = trunk[trunk.index(lower[0]) : chest_at]
    elif chest_at is None and jointed:
        b.put("spine", jointed[0], "first jointed trunk link (no arms)")
        chains["spine"] = trunk[trunk.index(jointed[0]) :]
        return
    upper = trunk[chest_at + 1 :] if chest_at is not None else []
    if not upper:
        return
    named_head = [x for x in upper if mm.has_word(x, _HEAD_WORDS)]
    top = trunk[-1]
    if named_head:
        head, why = named_head[0], f"named {mm.names[named_head[0]]}"
    elif not mm.jointed(top):
        head, why = top, "trunk body carrying the highest geom"
    elif above and all(len(mm.hinges(x)) == 1 for x in above):
        head, why = None, ""  # one serial chain of one-hinge links: the neck, carrying the head
    elif len(above) >= 2:
        head, why = above[-1], "last jointed trunk link (top)"
    else:
        head, why = None, ""
    neck_links = [x for x in above if head is None or trunk.index(x) < trunk.index(head)]
    if neck_links:
        b.put("neck", neck_links[0], "first jointed trunk link above the chest")
        chains["neck"] = trunk[trunk.index(neck_links[0]) : trunk.index(head) if head is not None else None]
    if head is not None:
        b.put("head", head, why)
        chains["head"] = trunk[trunk.index(head) :]


def _triple(v) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in v)
    return x, y, z


def _local(mm: _Model, body: int, world: np.ndarray) -> tuple[float, float, float]:
    return _triple(mm.xmat[body].T @ (world - mm.xpos[body]))


def _effector_points(b: _Builder, trunk: list[int], arms: dict, chains: dict) -> dict[str, EffectorPoint]:
    """Head and hand points: the role body's origin when it has one, else a point on a link."""
    mm = b.mm
    names = mm.names
    points: dict[str, EffectorPoint] = {}
    if "head" in b.roles:
        head = b.roles["head"]
        points["head"] = EffectorPoint(names[head], (0.0, 0.0, 0.0), "head body origin")
    else:
        carrier = trunk[-1]
        top = mm.points([carrier])
        if len(top):
            crown = top[np.argmax(top[:, 2])].copy()
            crown[:2] = mm.xpos[carrier][:2] if len(trunk) else crown[:2]
            points["head"] = EffectorPoint(
                names[carrier], _local(mm, carrier, crown), f"top of {names[carrier]}'s geoms (no head body)"
            )
    for side, (_, links) in arms.items():
        role = f"{side}_wrist"
        if role in b.roles:
            points[f"{side}_hand"] = EffectorPoint(names[b.roles[role]], (0.0, 0.0, 0.0), "wrist body origin")
            continue
        last = links[-1]
        own = mm.points([last])
        start = mm.xpos[b.roles.get(f"{side}_elbow", last)]
        if len(own):
            tip = own[np.argmax(np.linalg.norm(own - start, axis=1))]
            axis = mm.xpos[last] - start
            if np.linalg.norm(axis) < 1e-6:
                axis = tip - start
            axis = axis / max(np.linalg.norm(axis), 1e-9)
            end = start + axis * float(np.max((own - start) @ axis))
            points[f"{side}_hand"] = EffectorPoint(
                names[last], _local(mm, last, end), f"far end of {names[last]}'s geoms (no wrist body)"
            )
    return points
