"""Which body part a source joint's name suggests, across rig conventions.

Names are one kind of evidence among three (see `retarget.roles.source`): they label the parts
the tree and the rest pose found, and break ties. A name may suggest several parts
(`LeftShoulder` is the clavicle in Mixamo and the upper arm in the CMU 3ds Max release, `LeftLeg`
the shin in Mixamo and the thigh in SOMA), so every suggestion is only a hint.
"""

from __future__ import annotations

from .names import NameWords, split_name

# Part -> words that suggest it (after the side is taken out and modifiers glued on). Lists are
# per part, not per rig.
PART_WORDS: dict[str, tuple[str, ...]] = {
    "pelvis": ("pelvis", "hips", "hip", "root"),
    "spine": ("spine", "lowerback", "back", "abdomen", "lumbar", "waist", "belly", "torso"),
    "chest": ("chest", "thorax", "upperback", "spine", "ribcage", "ribs", "sternum"),
    "neck": ("neck", "lowerneck", "upperneck"),
    "head": ("head", "skull", "face"),
    "hip": ("thigh", "upleg", "upperleg", "femur", "hip", "leg"),
    "knee": ("shin", "lowleg", "lowerleg", "calf", "tibia", "knee", "leg"),
    "ankle": ("foot", "ankle", "feet"),
    "toe": ("toe", "toes", "toebase", "ball"),
    "collar": ("collar", "clavicle", "clav", "scapula", "shoulder"),
    "shoulder": ("upperarm", "uparm", "humerus", "shoulder", "shldr", "arm"),
    "elbow": ("forearm", "lowarm", "lowerarm", "elbow", "radius", "ulna"),
    "wrist": ("hand", "wrist", "palm"),
}
# Modifiers glued to the next word before matching, so `Up Leg` is the thigh and not a shin,
# `Fore Arm` the forearm and not an upper arm.
MODIFIERS = frozenset({"up", "upper", "low", "lower", "fore"})
_COMPOUNDS = frozenset({"toebase"})

#: Words of joints that mark a tip, not a bone start (`HeadTop_End`, `LeftToe_End`, `Nub`).
TIP_WORDS = frozenset({"end", "top", "tip", "nub", "site"})
#: Words of helper joints inside a limb chain that split a bone (`LeftArmTwist`, `UpperArmRoll`).
HELPER_WORDS = frozenset({"twist", "roll", "helper"})
#: Words of joints that hang off the head or hands and never take a role.
DETAIL_WORDS = frozenset(
    {
        "eye",
        "eyes",
        "jaw",
        "brow",
        "nose",
        "ear",
        "finger",
        "fingers",
        "thumb",
        "index",
        "middle",
        "ring",
        "pinky",
        "pinkie",
        "little",
        "digit",
        "knuckle",
    }
)


def _compounds(words: tuple[str, ...]) -> tuple[str, ...]:
    out: list[str] = []
    k = 0
    while k < len(words):
        if words[k] in MODIFIERS and k + 1 < len(words):
            out.append(words[k] + words[k + 1])
            k += 2
        elif k + 1 < len(words) and words[k] + words[k + 1] in _COMPOUNDS:
            out.append(words[k] + words[k + 1])
            k += 2
        else:
            out.append(words[k])
            k += 1
    return tuple(out)


def suggested_parts(name: str | NameWords) -> tuple[str, ...]:
    """Parts (keys of PART_WORDS) the name suggests, in PART_WORDS order; () for none.

    A detail (finger, eye) or tip word suggests nothing: `LeftHandIndex1` is not a wrist.
    """
    words = split_name(name).words if isinstance(name, str) else name.words
    if set(words) & (DETAIL_WORDS | TIP_WORDS):
        return ()
    present = set(_compounds(words))
    return tuple(part for part, options in PART_WORDS.items() if present & set(options))


def is_tip(name: str) -> bool:
    return bool(set(split_name(name).words) & TIP_WORDS)


def is_helper(name: str) -> bool:
    return bool(set(split_name(name).words) & HELPER_WORDS)


def is_detail(name: str) -> bool:
    return bool(set(split_name(name).words) & DETAIL_WORDS)
