"""A clip's complete joint map as TOML text: the user's starting point for a `--map` file.

`retarget map CLIP -o my_map.toml` writes it: every source role with the joint inferred for it,
what it was inferred from and the other joints of its chain (as comments), roles not found as
commented lines to fill in, and the target model's roles, effectors and solver hints. The file
reads back through `retarget.jointmap.load_convention` to the same table.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

from .. import __version__
from ..errors import JointMapError


def toml_string(text: str) -> str:
    """A TOML basic string (JSON escapes are valid TOML escapes)."""
    return json.dumps(text, ensure_ascii=False)


def _value(value) -> str:
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_value(v)}" for k, v in value.items()) + " }"
    raise JointMapError(f"no TOML form for {value!r} (expected a string, number, boolean, list or table)")


def _comment(text: str) -> list[str]:
    return [f"# {line}" if line else "#" for line in text.splitlines()]


def render_map(
    name: str,
    description: str,
    roles: Mapping[str, str],
    evidence: Mapping[str, str],
    alternatives: Mapping[str, tuple[str, ...]],
    unsure: tuple[str, ...],
    warnings: tuple[str, ...],
    all_roles: tuple[str, ...],
    missing_candidates: Mapping[str, tuple[str, ...]],
    target,
    schema_path: str,
) -> str:
    """The TOML text of a complete map (see the module docstring). `target`: a TargetMap or None."""
    lines = _comment(
        f"Joint map written by `retarget map` (retarget {__version__}).\n"
        "Source roles were inferred from the skeleton's tree, first pose and names. Edit what is\n"
        "wrong and pass this file with --map FILE. A map only needs what differs from the\n"
        "inference: lines you delete are inferred again. Schema: " + schema_path
    )
    for warning in warnings:
        lines.append(f"# WARNING: {warning}")
    lines += [f"name = {toml_string(name)}", f"description = {toml_string(description)}", "", "[roles]"]
    for role in all_roles:
        if role in roles:
            lines.append(f"# {'UNSURE: ' if role in unsure else ''}{evidence.get(role, '')}")
            others = [a for a in alternatives.get(role, ()) if a != roles[role]]
            if others:
                lines.append(f"#   other joints of the chain: {', '.join(others)}")
            lines.append(f"{role} = {toml_string(roles[role])}")
        else:
            candidates = missing_candidates.get(role, ())
            hint = f"candidates by name: {', '.join(candidates)}" if candidates else "no joint found"
            lines.append(f"# {role}: not inferred ({hint})")
            lines.append(f"# {role} = {toml_string(candidates[0] if candidates else 'JOINT_NAME')}")
    if target is not None:
        origin = target.path or "guessed from body names"
        lines += ["", f"# Target model {target.name} ({origin})", "[target]"]
        lines += [f"{role} = {toml_string(body)}" for role, body in target.roles.items()]
        if target.effectors:
            lines += ["", "[target.effectors]"]
            lines += [f"{name} = {toml_string(frame)}" for name, frame in target.effectors.items()]
        joints = dict(target.solver.get("joints", {}))
        if joints:
            lines += ["", "[target.solver.joints]"]
            lines += [f"{joint} = {_value(dict(spec))}" for joint, spec in joints.items()]
    return "\n".join(lines) + "\n"
