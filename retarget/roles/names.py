"""Joint and body names split into lower-case words, with the body side taken out.

Rigs spell the same bone many ways: `LeftUpLeg`, `left_thigh`, `thigh.L`, `lfemur`, `LHipJoint`,
`mixamorig:LeftArm`, `Character1_RightShoulder`, `rShldr`, `spine.001`. `split_name` reduces each
to its side, its words and its trailing index, so that role inference can compare words instead
of exact names. It knows nothing of roles: which words mean which bone is decided elsewhere.

Rules, in order:
1. A namespace (`ns:`, `ns|`, Maya/Mixamo style) is dropped: only the text after the last `:` or
   `|` counts.
2. The text is cut at every non-alphanumeric character, at lower-to-upper case changes
   (`LeftUpLeg`), before the last capital of a capital run that starts a word (`LHipJoint` ->
   L, Hip, Joint), and between letters and digits.
3. A lower-case run that glues known words (`lowerback`, `upperarm`, `toebase`) is segmented into
   them when every piece is a known word; one glued `l`/`r` side letter in front of known words
   (`lhand`, `rfemur`, `lhipjoint`) becomes a side.
4. `left`/`l`/`lft`/`lt` and `right`/`r`/`rgt`/`rt` anywhere are the side; the last number is
   the index (`Spine2` -> 2, `spine.001` -> 1), and the other numbers are dropped.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache

LEFT_WORDS = frozenset({"left", "l", "lft", "lt"})
RIGHT_WORDS = frozenset({"right", "r", "rgt", "rt"})

# Words that appear in humanoid bone names across conventions. Glued runs are segmented only into
# these, so a word that is missing here stays whole (never split into nonsense).
KNOWN_WORDS = frozenset(
    """
    hip hips pelvis root torso trunk waist abdomen abdomenlower abdomenupper belly lumbar back
    lowerback upperback spine chest thorax ribs ribcage sternum neck head skull face jaw eye eyes
    brow nose ear top end site tip nub
    thigh upleg leg femur knee shin calf tibia fibula lowleg ankle foot feet heel toe toes ball
    sole tarsal metatarsal
    collar clavicle clav scapula shoulder shldr arm uparm humerus forearm lowarm elbow radius
    ulna wrist hand palm carpal finger fingers thumb index middle ring pinky little pinkie
    digit knuckle
    up upper low lower fore in mid base joint bone link roll pitch yaw twist rot helper
    character bip biped def org mch ctrl
""".split()
)

_CAMEL = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


@dataclass(frozen=True)
class NameWords:
    """One name taken apart.

    side: "left", "right" or None. words: lower-case words without the side words.
    index: the last number in the name (`spine.001` -> 1), None without one.
    """

    name: str
    side: str | None
    words: tuple[str, ...]
    index: int | None


@lru_cache(maxsize=256)
def _segment(run: str) -> tuple[str, ...] | None:
    """`run` as a sequence of KNOWN_WORDS (fewest pieces), or None when it is not one."""
    if run in KNOWN_WORDS:
        return (run,)
    best: tuple[str, ...] | None = None
    for cut in range(len(run) - 1, 1, -1):
        head = run[:cut]
        if head in KNOWN_WORDS:
            rest = _segment(run[cut:])
            if rest is not None and (best is None or len(rest) + 1 < len(best)):
                best = (head,) + rest
    return best


def _glued_side(run: str) -> tuple[str | None, tuple[str, ...]]:
    """(side, words) of one lower-case run, with a glued side letter (`lhand`) split off."""
    if run in LEFT_WORDS:
        return "left", ()
    if run in RIGHT_WORDS:
        return "right", ()
    whole = _segment(run)
    if whole is not None:
        return None, whole
    if len(run) > 2 and run[0] in "lr":
        rest = _segment(run[1:])
        if rest is not None:
            return ("left" if run[0] == "l" else "right"), rest
    return None, (run,)


def split_name(name: str) -> NameWords:
    """Side, words and index of a joint or body name (see the module docstring for the rules)."""
    text = re.split(r"[:|]", name)[-1]
    side: str | None = None
    words: list[str] = []
    index: int | None = None
    for chunk in re.split(r"[^A-Za-z0-9]+", text):
        for piece in _CAMEL.findall(chunk):
            if piece.isdigit():
                index = int(piece)
                continue
            piece_side, piece_words = _glued_side(piece.lower())
            side = side or piece_side
            words.extend(piece_words)
    return NameWords(name=name, side=side, words=tuple(words), index=index)


def common_prefix(names: Iterable[str]) -> str:
    """The rig-wide prefix every name starts with (`Character1_`, `Bip01 `), cut at a separator.

    Only a prefix that ends in a non-alphanumeric character counts, so `Left`/`Right` never
    become a prefix; "" when the names share none.
    """
    names = list(names)
    if len(names) < 2:
        return ""
    first, last = min(names), max(names)
    size = 0
    while size < min(len(first), len(last)) and first[size] == last[size]:
        size += 1
    prefix = first[:size]
    cut = max((i for i, ch in enumerate(prefix) if not ch.isalnum()), default=-1)
    return prefix[: cut + 1]


def sides_of(names: Sequence[str]) -> list[str | None]:
    """The side of each name (see `split_name`)."""
    return [split_name(name).side for name in names]
