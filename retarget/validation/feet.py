"""Which bodies are the feet of a target model.

Order of preference: explicit body names (e.g. the `[roles]` left_ankle / right_ankle of the
target's sidecar TOML), then body names that mention a foot part with a side cue (`foot_left`,
`LeftFoot`, `l_ankle`, `RightToeBase`, `lfoot`; `foot_by_name`, the one foot finder by name),
then geometry (the lowest leaf bodies of the rest pose,
left = +Y as in MuJoCo's convention of facing +X).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ModelError, UnknownNameError
from ..mjcf import body_depths
from ..roles.names import split_name

FOOT_WORDS = ("foot", "ankle", "toe", "heel", "sole")
ROLE_KEYS = {"left": ("left_ankle", "left_foot"), "right": ("right_ankle", "right_foot")}


def is_foot_name(name: str) -> bool:
    """Whether a body name mentions a foot part (a word starting with foot/ankle/toe/heel/sole,
    words as `roles.names.split_name` cuts them: `LeftToeBase`, `lfoot`, `ankle_roll_link`)."""
    return any(word.startswith(part) for word in split_name(name).words for part in FOOT_WORDS)


def foot_by_name(names: Sequence[str], side: str, depths: Sequence[int] | np.ndarray | None = None) -> int | None:
    """Index in `names` of the `side` ("left" / "right") foot, or None: a name that mentions a
    foot part (`is_foot_name`) on that side (`roles.names.split_name`). Of several, the one
    nearest the root when `depths` (each name's depth in its tree) is given, else the first."""
    matches = [i for i, name in enumerate(names) if split_name(name).side == side and is_foot_name(name)]
    if not matches:
        return None
    return min(matches, key=lambda i: (depths[i], i)) if depths is not None else matches[0]


def _body_names(model: mujoco.MjModel) -> list[str]:
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or "" for i in range(model.nbody)]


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
    depths = body_depths(model.body_parentid)
    for side in ("left", "right"):
        if side in chosen:
            continue
        found = foot_by_name(names[1:], side, depths[1:])  # the world is no foot
        if found is not None:
            chosen[side] = found + 1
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
        raise ModelError(
            "no feet found: no body name mentions foot/ankle/toe with a left/right cue, "
            "and the rest pose has no low leaf bodies on both sides; name them in the "
            "target's [roles] (left_ankle, right_ankle)"
        )
    return out
