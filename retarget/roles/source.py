"""Roles of any humanoid source skeleton, inferred from its tree, its first pose and its names.

The tree and the bone lengths decide; names label and break ties (they mislead across rigs:
`LeftShoulder` is the clavicle in Mixamo and the upper arm in the CMU 3ds Max release).

1. Lengths: link lengths come from the first frame's forward kinematics; every length threshold
   is a fraction of the tree's diameter D (the longest bone path between two leaves, about hand
   to foot), so units and proportions do not matter.
2. Limb-like branch: a child subtree whose longest path spans at least two bones and LIMB_FRACTION
   of D (legs, arms and the trunk are; fingers, eyes, toes and single mesh/helper bones are not).
3. Pelvis: the joint nearest the root with three or more limb-like branches (a root above the
   hips is skipped). Its heaviest branch (most bone length) is the trunk, the next two the legs.
   Failing that, a joint with two limb-like branches (the legs) whose parent holds the trunk.
4. Chest: walking up the trunk (always into the heaviest child), the first joint with two
   limb-like branches: the arms (the two longest). Its heaviest other child starts the head chain.
   Spine: the trunk joint right above the pelvis, when it is not the chest. A branching joint
   named neck (3ds Max Biped hangs the clavicles there) is the neck, the one below it the chest.
5. Limb chains follow the child with the longest reach (names of the wanted part win when
   present). The two long bones are the consecutive pair of segments with the largest summed
   length (thigh + shin, upper arm + forearm), skipping twist/roll helpers: hip/shoulder at the
   first's start, knee/elbow at the second's, ankle/wrist at its end (an End Site when the clip
   has no foot or hand joint). The joint before the shoulder is the collar; the joint after the
   ankle is the toe (the one named toe, else the next real joint).
6. Head chain: its joints without tip or detail words (HeadTop_End, eyes): the one named head,
   else the last, is the head; the first, when different, the neck.
7. Sides: the body's lateral axis is up x forward, forward from the feet (ankle to toe tip, from
   the first frame). Left leg and left arm are on +lateral. When the pose cannot tell (no feet),
   names decide; names that contradict the pose are overruled with a warning.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .names import split_name
from .words import is_detail, is_helper, is_tip, suggested_parts

LIMB_FRACTION = 0.15
# Links shorter than this fraction of D count as zero length (joints at one place).
COINCIDENT_FRACTION = 0.01
# A second-best long-bone pair within this ratio of the best makes the limb roles unsure.
CLOSE_RATIO = 0.9
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class RoleGuess:
    """One inferred role: the joint, why, and what else was considered."""

    role: str
    joint: str
    evidence: str
    sure: bool = True
    alternatives: tuple[str, ...] = ()


@dataclass(frozen=True)
class InferredRoles:
    """The role table of one skeleton.

    guesses: role -> RoleGuess for the roles found (roles the skeleton lacks are absent).
    warnings: notes the user should see (mirrored names, a side the pose cannot tell).
    """

    guesses: Mapping[str, RoleGuess]
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "guesses", MappingProxyType(dict(self.guesses)))
        object.__setattr__(self, "warnings", tuple(self.warnings))

    @property
    def roles(self) -> dict[str, str]:
        return {role: guess.joint for role, guess in self.guesses.items()}

    @property
    def unsure(self) -> tuple[str, ...]:
        return tuple(role for role, guess in self.guesses.items() if not guess.sure)


class _Tree:
    """Parents, children and first-frame geometry of a skeleton (indices in file order)."""

    def __init__(
        self,
        names: Sequence[str],
        parents: Sequence[int] | np.ndarray,
        positions: np.ndarray,
        end_site: Sequence[bool] | np.ndarray,
    ):
        self.names = list(names)
        self.parents = [int(p) for p in parents]
        self.pos = np.array(positions, dtype=float)
        self.end_site = [bool(e) for e in end_site]
        n = len(self.names)
        self.children: list[list[int]] = [[] for _ in range(n)]
        for j in range(1, n):
            self.children[self.parents[j]].append(j)
        self.link = np.zeros(n)
        for j in range(1, n):
            self.link[j] = float(np.linalg.norm(self.pos[j] - self.pos[self.parents[j]]))
        # A root with one child is a placement joint (a `Root` on the floor above `Hips`): its
        # link is a trajectory, not a bone.
        if len(self.children[0]) == 1:
            self.link[self.children[0][0]] = 0.0
        # A stub (an End Site, or a joint with only End Sites below) longer than the longest bone
        # between two real joints is an exporter's artefact (a 1.6 m "hand tip", a 1 m mesh bone
        # beside the hand), not a bone: it is moved onto its parent.
        stub = [not any(not self.end_site[c] for c in self.children[j]) for j in range(n)]
        longest = max((self.link[j] for j in range(1, n) if not stub[j]), default=0.0)
        self.dropped = [j for j in range(1, n) if stub[j] and longest > 0 and self.link[j] > longest]
        for j in self.dropped:
            for k in [j] + self.children[j]:
                self.link[k] = 0.0
                self.pos[k] = self.pos[self.parents[j]]
        # reach: longest bone path below j [m]; mass: total bone length below j [m]
        self.reach = np.zeros(n)
        self.mass = np.zeros(n)
        for j in range(n - 1, -1, -1):  # parents[j] < j: children are done first
            for c in self.children[j]:
                self.mass[j] += self.link[c] + self.mass[c]
                if self.link[c] + self.reach[c] > self.reach[j]:
                    self.reach[j] = self.link[c] + self.reach[c]
        self.diameter = self._diameter()

    def size(self, child: int) -> float:
        """Length of the longest path from the parent of `child` down through it."""
        return float(self.link[child] + self.reach[child])

    def _diameter(self) -> float:
        n = len(self.names)
        adjacency: list[list[tuple[int, float]]] = [[] for _ in range(n)]
        for j in range(1, n):
            adjacency[j].append((self.parents[j], self.link[j]))
            adjacency[self.parents[j]].append((j, self.link[j]))

        def farthest(start: int) -> tuple[int, float]:
            dist = np.full(n, -1.0)
            dist[start] = 0.0
            stack = [start]
            while stack:
                node = stack.pop()
                for other, length in adjacency[node]:
                    if dist[other] < 0:
                        dist[other] = dist[node] + length
                        stack.append(other)
            far = int(np.argmax(dist))
            return far, float(dist[far])

        end, _ = farthest(0)
        _, length = farthest(end)
        return length

    def limb_like(self, child: int) -> bool:
        return self.size(child) >= LIMB_FRACTION * self.diameter and self._bones_below(child) >= 2

    def _bones_below(self, child: int) -> int:
        """Bones on the longest path from the parent of `child` through it (non-zero links)."""
        eps = COINCIDENT_FRACTION * self.diameter
        count = int(self.link[child] > eps)
        joint = child
        while self.children[joint]:
            joint = max(self.children[joint], key=self.size)
            count += int(self.link[joint] > eps)
        return count

    def depth(self, j: int) -> int:
        d = 0
        while self.parents[j] >= 0:
            j, d = self.parents[j], d + 1
        return d


class InferenceError(Exception):
    """The tree does not show a humanoid's five branches; carries what was found."""


def _chain(tree: _Tree, start: int, want: Sequence[str] = ()) -> list[int]:
    """Joints from `start` down to a leaf: into the child named as one of `want`, else the longest."""
    chain = [start]
    while tree.children[chain[-1]]:
        options = [c for c in tree.children[chain[-1]] if not is_detail(tree.names[c])] or tree.children[chain[-1]]
        named = [
            c
            for c in options
            if set(suggested_parts(tree.names[c])) & set(want) and tree.size(c) >= COINCIDENT_FRACTION * tree.diameter
        ]
        chain.append(max(named or options, key=tree.size))
    return chain


def _long_bones(
    tree: _Tree, chain: list[int], parts: tuple[str, str, str], hand: bool
) -> tuple[int, int, int, bool, str]:
    """(start, middle, end) chain positions of the two long bones, whether clearly so, and why.

    Pairs of consecutive segments within CLOSE_RATIO of the longest pair compete (CMU clavicles
    are nearly as long as the forearm): for an arm, first the pair whose end is the hand (where
    the fingers branch, or the chain's last point); then the names of the three joints; then
    the length.
    """
    points = [k for k, j in enumerate(chain) if k == 0 or not is_helper(tree.names[j])]
    if len(points) < 3:
        raise InferenceError(f"the chain from {tree.names[chain[0]]} has fewer than two bones")
    seg = [float(np.linalg.norm(tree.pos[chain[b]] - tree.pos[chain[a]])) for a, b in zip(points, points[1:])]
    eps = COINCIDENT_FRACTION * tree.diameter

    def at_hand(k: int) -> bool:
        for later in chain[points[k] :]:
            if np.linalg.norm(tree.pos[later] - tree.pos[chain[points[k]]]) > eps:
                return False
            if sum(1 for c in tree.children[later] if not tree.end_site[c]) >= 2 or later == chain[-1]:
                return True
        return False

    def named(i: int) -> int:
        return sum(part in suggested_parts(tree.names[chain[points[i + k]]]) for k, part in enumerate(parts))

    sums = [seg[i] + seg[i + 1] for i in range(len(seg) - 1)]
    best = max(sums)
    close = [i for i in range(len(sums)) if sums[i] >= CLOSE_RATIO * best]
    i = max(close, key=lambda i: (hand and at_hand(i + 2), named(i), sums[i]))
    clear = len(close) == 1
    why = f"long bones {seg[i]:.3g} + {seg[i + 1]:.3g} m"
    if not clear:
        reasons = (["the hand follows"] if hand and at_hand(i + 2) else []) + (
            [f"{named(i)}/3 names fit"] if named(i) else []
        )
        why += f"; a {max(sums[k] for k in close if k != i):.3g} m pair is close, chosen as {' and '.join(reasons) or 'longer'}"
    return points[i], points[i + 1], points[i + 2], clear or (hand and at_hand(i + 2)) or named(i) == 3, why


def _names_agree(name: str, part: str) -> str:
    parts = suggested_parts(name)
    if not parts:
        return ""
    return "; name agrees" if part in parts else f"; name suggests {'/'.join(parts)}"


@dataclass
class _Side:
    """One limb found in the tree, before its side is known."""

    kind: str  # "leg" or "arm"
    chain: list[int]
    roles: dict[str, tuple[int, str, bool]]  # part -> (joint, evidence, sure)


def _leg(tree: _Tree, start: int) -> _Side:
    chain = _chain(tree, start, ("hip", "knee", "ankle", "toe"))
    a, b, c, clear, why = _long_bones(tree, chain, ("hip", "knee", "ankle"), hand=False)
    roles = {
        "hip": (chain[a], f"thigh start ({why})", clear),
        "knee": (chain[b], f"shin start ({why})", clear),
        "ankle": (chain[c], f"shin end ({why})", clear),
    }
    after = [j for j in chain[c + 1 :] if not tree.end_site[j] and not is_tip(tree.names[j])]
    named = [j for j in after if "toe" in suggested_parts(tree.names[j])]
    if named or after:
        toe = (named or after)[0]
        roles["toe"] = (toe, "named toe after the ankle" if named else "first joint after the ankle", True)
    return _Side("leg", chain, roles)


def _arm(tree: _Tree, start: int) -> _Side:
    chain = _chain(tree, start, ("collar", "shoulder", "elbow", "wrist"))
    a, b, c, clear, why = _long_bones(tree, chain, ("shoulder", "elbow", "wrist"), hand=True)
    roles = {
        "shoulder": (chain[a], f"upper arm start ({why})", clear),
        "elbow": (chain[b], f"forearm start ({why})", clear),
        "wrist": (chain[c], f"forearm end ({why})" + (", an End Site" if tree.end_site[chain[c]] else ""), clear),
    }
    if a > 0:
        roles["collar"] = (chain[a - 1], "joint before the upper arm", True)
    return _Side("arm", chain, roles)


def _forward(tree: _Tree, legs: Sequence[_Side]) -> np.ndarray | None:
    """Horizontal facing direction from the feet (ankle -> toe tip), None when they show none."""
    total = np.zeros(3)
    for leg in legs:
        ankle = leg.roles["ankle"][0]
        tip = leg.chain[-1]
        d = tree.pos[tip] - tree.pos[ankle]
        d[2] = 0.0
        if np.linalg.norm(d) < 2 * COINCIDENT_FRACTION * tree.diameter:
            return None
        total += d / np.linalg.norm(d)
    norm = np.linalg.norm(total)
    return None if norm < 1.0 else total / norm


def _name_side(tree: _Tree, limb: _Side) -> str | None:
    votes = [split_name(tree.names[j]).side for j, _, _ in limb.roles.values()]
    votes = [v for v in votes if v]
    if not votes:
        return None
    left = votes.count("left")
    return "left" if left * 2 > len(votes) else "right" if left * 2 < len(votes) else None


def _assign_sides(
    tree: _Tree, pair: list[_Side], anchor: str, lateral: np.ndarray | None, warnings: list[str]
) -> tuple[dict[str, _Side], str, bool]:
    """{"left": limb, "right": limb}, the evidence text and whether it is sure."""
    first, second = pair
    names = (_name_side(tree, first), _name_side(tree, second))
    named = names in (("left", "right"), ("right", "left"))
    if lateral is not None:
        offset = tree.pos[first.roles[anchor][0]] - tree.pos[second.roles[anchor][0]]
        first_left = float(offset @ lateral) > 0
        how = "pose"
        if named and (names[0] == "left") != first_left:
            warnings.append(
                f"the {first.kind} names say left/right the other way round from the pose; "
                f"the pose wins ({tree.names[first.roles[anchor][0]]} is on the "
                f"{'left' if first_left else 'right'})"
            )
            how += " (names disagree)"
        elif named:
            how += " and names"
        sure = True
    elif named:
        first_left, how, sure = names[0] == "left", "names (the feet show no facing)", True
    else:
        first_left, how, sure = True, "a guess (neither feet nor names tell)", False
        warnings.append(f"cannot tell the left {first.kind} from the right one; check it with --map")
    ordered = {"left": first, "right": second} if first_left else {"left": second, "right": first}
    return ordered, how, sure


def infer_roles(
    names: Sequence[str],
    parents: Sequence[int] | np.ndarray,
    positions: np.ndarray,
    end_site: Sequence[bool] | np.ndarray,
) -> InferredRoles:
    """Roles of a skeleton from its tree and first-frame world positions (J, 3) [m], Z-up.

    Raises `InferenceError` when the tree has no pelvis with two legs and a trunk, or no chest
    with two arms.
    """
    tree = _Tree(names, parents, positions, end_site)
    if tree.diameter <= 0:
        raise InferenceError("every joint sits at one point")
    pelvis = None
    for j in sorted(range(len(tree.names)), key=tree.depth):
        limbs = [c for c in tree.children[j] if tree.limb_like(c)]
        if len(limbs) >= 3:
            pelvis, pelvis_limbs = j, limbs
            break
    if pelvis is None:  # the legs and the trunk hang from two joints: a root above a leg joint
        for j in sorted(range(1, len(tree.names)), key=tree.depth):
            leg_joints = [c for c in tree.children[j] if tree.limb_like(c)]
            above = [c for c in tree.children[tree.parents[j]] if c != j and tree.limb_like(c)]
            if len(leg_joints) == 2 and above:
                pelvis, pelvis_limbs = j, [max(above, key=lambda c: tree.mass[c])] + leg_joints
                break
    if pelvis is None:
        raise InferenceError("no joint has two legs and a trunk below it")
    pelvis_limbs[1:] = sorted(pelvis_limbs[1:], key=lambda c: tree.mass[c], reverse=True)
    if tree.parents[pelvis_limbs[0]] == pelvis:
        pelvis_limbs.sort(key=lambda c: tree.mass[c], reverse=True)
    trunk_start, leg_starts = pelvis_limbs[0], pelvis_limbs[1:3]
    trunk = [pelvis, trunk_start]
    chest = None
    while True:
        joint = trunk[-1]
        limbs = [c for c in tree.children[joint] if tree.limb_like(c)]
        if len(limbs) >= 2:
            chest = joint
            break
        if not tree.children[joint]:
            break
        trunk.append(max(tree.children[joint], key=lambda c: tree.mass[c]))
    if chest is None:
        raise InferenceError(f"no joint above {tree.names[pelvis]} has two arms below it")
    limbs.sort(key=tree.size, reverse=True)
    arm_starts = limbs[:2]
    rest = [c for c in tree.children[chest] if c not in arm_starts]
    guesses: dict[str, RoleGuess] = {}
    warnings: list[str] = []

    def put(role: str, joint: int, evidence: str, sure: bool = True, alternatives: Sequence[int] = ()) -> None:
        part = role.split("_", 1)[-1]
        name = tree.names[joint]
        agree = _names_agree(name, part)
        guesses[role] = RoleGuess(
            role, name, evidence + agree, sure, tuple(tree.names[a] for a in alternatives if a != joint)
        )

    put(
        "pelvis",
        pelvis,
        f"{len(pelvis_limbs)} limb-like branches (two legs and the trunk)"
        if tree.parents[trunk_start] == pelvis
        else "the two legs branch here; the trunk hangs from its parent",
    )
    # 3ds Max Biped hangs the clavicles from the neck: a branching joint named neck (and not
    # chest or spine) is the neck, the trunk joint below it the chest.
    neck_parts = set(suggested_parts(tree.names[chest]))
    arms_on_neck = "neck" in neck_parts and not neck_parts & {"chest", "spine"} and trunk[-2] != pelvis
    if arms_on_neck:
        put("neck", chest, "the arms branch here, and it is named neck")
        chest = trunk[-2]
        trunk = trunk[:-1]
        put("chest", chest, "trunk joint below the neck the arms branch from")
    else:
        put("chest", chest, "the arms branch here")
    if trunk_start != chest:
        put("spine", trunk_start, "trunk joint right above the pelvis", alternatives=trunk[2:])
    if rest:
        head_start = max(rest, key=lambda c: tree.mass[c] + tree.link[c])
        head_chain = [
            j
            for j in _chain(tree, head_start, ("neck", "head"))
            if not tree.end_site[j] and not is_tip(tree.names[j]) and not is_detail(tree.names[j])
        ]
        if head_chain:
            named = [j for j in head_chain if "head" in suggested_parts(tree.names[j])]
            head = named[0] if named else head_chain[-1]
            put(
                "head",
                head,
                "named head in the head chain" if named else "top joint of the head chain",
                alternatives=head_chain,
            )
            if head_chain[0] != head and not arms_on_neck:
                put("neck", head_chain[0], "first joint of the head chain", alternatives=head_chain)
    legs = [_leg(tree, s) for s in leg_starts]
    arms = [_arm(tree, s) for s in arm_starts]
    forward = _forward(tree, legs)
    lateral = None if forward is None else np.cross(UP, forward)
    for pair, anchor in ((legs, "hip"), (arms, "shoulder")):
        sided, how, side_sure = _assign_sides(tree, pair, anchor, lateral, warnings)
        for side, limb in sided.items():
            for part, (joint, evidence, sure) in limb.roles.items():
                put(f"{side}_{part}", joint, f"{evidence}; side: {how}", sure and side_sure, alternatives=limb.chain)
    return InferredRoles(guesses, tuple(warnings))
