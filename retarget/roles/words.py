"""Which body part a source joint's name suggests, across rig conventions.

Names are one kind of evidence among three (see `retarget.roles.source`): they label the parts
the tree and the rest pose found, and break ties. A name may suggest several parts
(`LeftShoulder` is the clavicle in Mixamo and the upper arm in the CMU 3ds Max release, `LeftLeg`
the shin in Mixamo and the thigh in SOMA), so every suggestion is only a hint.
"""

from __future__ import annotations

from .names import NameWords, split_name

# Part -> word sequences that suggest it. A sequence matches when its words appear consecutively
# in the name's words (after the side is taken out). Lists are per part, not per rig.
PART_WORDS: dict[str, tuple[tuple[str, ...], ...]] = {
    "pelvis": (("pelvis",), ("hips",), ("hip",), ("root",)),
    "spine": (("spine",), ("lowerback",), ("lower", "back"), ("back",), ("abdomen",), ("lumbar",),
              ("waist",), ("belly",), ("torso",)),
    "chest": (("chest",), ("thorax",), ("upperback",), ("upper", "back"), ("spine",), ("ribcage",),
              ("ribs",), ("sternum",)),
    "neck": (("neck",),),
    "head": (("head",), ("skull",), ("face",)),
    "hip": (("thigh",), ("upleg",), ("up", "leg"), ("upper", "leg"), ("femur",), ("hip",), ("leg",)),
    "knee": (("shin",), ("low", "leg"), ("lower", "leg"), ("calf",), ("tibia",), ("knee",), ("leg",)),
    "ankle": (("foot",), ("ankle",), ("feet",)),
    "toe": (("toe",), ("toes",), ("ball",), ("toe", "base")),
    "collar": (("collar",), ("clavicle",), ("clav",), ("scapula",), ("shoulder",)),
    "shoulder": (("upper", "arm"), ("up", "arm"), ("uparm",), ("humerus",), ("shoulder",), ("shldr",),
                 ("arm",)),
    "elbow": (("forearm",), ("fore", "arm"), ("low", "arm"), ("lower", "arm"), ("elbow",), ("radius",),
              ("ulna",)),
    "wrist": (("hand",), ("wrist",), ("palm",)),
}

#: Words of joints that mark a tip, not a bone start (`HeadTop_End`, `LeftToe_End`, `Nub`).
TIP_WORDS = frozenset({"end", "top", "tip", "nub", "site"})
#: Words of helper joints inside a limb chain that split a bone (`LeftArmTwist`, `UpperArmRoll`).
HELPER_WORDS = frozenset({"twist", "roll", "helper"})
#: Words of joints that hang off the head or hands and never take a role.
DETAIL_WORDS = frozenset({"eye", "eyes", "jaw", "brow", "nose", "ear", "finger", "fingers", "thumb",
                          "index", "middle", "ring", "pinky", "pinkie", "little", "digit", "knuckle"})


def _contains(words: tuple[str, ...], sequence: tuple[str, ...]) -> bool:
    size = len(sequence)
    return any(words[i:i + size] == sequence for i in range(len(words) - size + 1))


def suggested_parts(name: str | NameWords) -> tuple[str, ...]:
    """Parts (keys of PART_WORDS) the name suggests, in PART_WORDS order; () for none.

    A detail (finger, eye) or tip word suggests nothing: `LeftHandIndex1` is not a wrist.
    """
    words = split_name(name).words if isinstance(name, str) else name.words
    if set(words) & (DETAIL_WORDS | TIP_WORDS):
        return ()
    return tuple(part for part, options in PART_WORDS.items() if any(_contains(words, o) for o in options))


def is_tip(name: str) -> bool:
    return bool(set(split_name(name).words) & TIP_WORDS)


def is_helper(name: str) -> bool:
    return bool(set(split_name(name).words) & HELPER_WORDS)


def is_detail(name: str) -> bool:
    return bool(set(split_name(name).words) & DETAIL_WORDS)
