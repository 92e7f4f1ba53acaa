"""Which bodies are the feet of a target model.

Order of preference: explicit body names (e.g. the `[roles]` left_ankle / right_ankle of the
target's sidecar TOML), then body names that mention a foot part with a side cue (`foot_left`,
`LeftFoot`, `l_ankle`, `RightToeBase`), then geometry (the lowest leaf bodies of the rest pose,
left = +Y as in MuJoCo's convention of facing +X).
"""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ModelError, UnknownNameError

FOOT_WORDS = ("foot", "ankle", "toe", "heel", "sole")
LEFT_WORDS = frozenset({"left", "l", "lt", "lft"})
RIGHT_WORDS = frozenset({"right", "r", "rt", "rgt"})
ROLE_KEYS = {"left": ("left_ankle", "left_foot"), "right": ("right_ankle", "right_foot")}


def _tokens(name: str) -> list[str]:
    return [t.lower() for t in re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+", name)]


def _is_foot_part(tokens: list[str]) -> bool:
    return any(t.startswith(w) for t in tokens for w in FOOT_WORDS)


def name_side(name: str) -> str | None:
    """"left", "right" or None from a body name's side cue."""
    tokens = _tokens(name)
    if LEFT_WORDS.intersection(tokens):
        return "left"
    if RIGHT_WORDS.intersection(tokens):
        return "right"
    for t in tokens:  # glued prefixes: "lfoot", "rankle"
        for w in FOOT_WORDS:
            if t in ("l" + w, "l" + w + "s"):
                return "left"
            if t in ("r" + w, "r" + w + "s"):
                return "right"
    return None


def _body_names(model: mujoco.MjModel) -> list[str]:
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or "" for i in range(model.nbody)]


def _depth(model: mujoco.MjModel, body: int) -> int:
    depth = 0
    while body > 0:
        body = int(model.body_parentid[body])
        depth += 1
    return depth


def roles_from_sidecar(model_path: str | Path | None) -> dict[str, str]:
    """`[roles]` of the sidecar TOML beside an MJCF (`humanoid.xml` -> `humanoid.toml`); {} when
    there is none. A sidecar that cannot be read raises `JointMapError` naming the file (read
    as `retarget run` reads it): a broken file must not silently become feet guessed from the
    geometry."""
    if not model_path:
        return {}
    sidecar = Path(model_path).with_suffix(".toml")
    if not sidecar.is_file():
        return {}
    from ..jointmap import read_sidecar  # the role machinery is not needed to find feet by name

    return dict(read_sidecar(sidecar).roles)


def find_feet(model: mujoco.MjModel, roles: dict[str, str] | None = None) -> tuple[int, int]:
    """Body ids (left, right) of the feet; raises `ModelError` when none can be told apart."""
    names = _body_names(model)
    roles = roles or {}
    chosen: dict[str, int] = {}
    for side, keys in ROLE_KEYS.items():
        for key in keys:
            if key in roles:
                if roles[key] not in names:
                    raise UnknownNameError(f"body for role {key}", roles[key], names[1:])
                chosen[side] = names.index(roles[key])
                break
    for side in ("left", "right"):
        if side in chosen:
            continue
        matches = [b for b in range(1, model.nbody)
                   if _is_foot_part(_tokens(names[b])) and name_side(names[b]) == side]
        if matches:
            chosen[side] = min(matches, key=lambda b: (_depth(model, b), b))
    if len(chosen) < 2:
        chosen = {**_feet_by_geometry(model), **chosen}
    if chosen["left"] == chosen["right"]:
        raise ModelError(f"could not tell the left foot from the right one (both {names[chosen['left']]!r})")
    return chosen["left"], chosen["right"]


def _feet_by_geometry(model: mujoco.MjModel) -> dict[str, int]:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    has_child = np.zeros(model.nbody, bool)
    has_child[model.body_parentid[1:]] = True
    leaves = [b for b in range(1, model.nbody) if not has_child[b]]
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        cands = [b for b in leaves if sign * data.xpos[b, 1] > 1e-6]
        if cands:
            out[side] = min(cands, key=lambda b: data.xpos[b, 2])
    if len(out) < 2:
        raise ModelError("no feet found: no body name mentions foot/ankle/toe with a left/right cue, "
                         "and the rest pose has no low leaf bodies on both sides; name them in the "
                         "target's [roles] (left_ankle, right_ankle)")
    return out


def subtree_bodies(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Ids of `body` and all its descendants."""
    inside = np.zeros(model.nbody, bool)
    inside[body] = True
    for b in range(body + 1, model.nbody):  # bodies are in topological order
        inside[b] = inside[model.body_parentid[b]]
    return np.flatnonzero(inside)
