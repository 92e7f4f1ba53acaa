"""The schema of a joint map TOML file (`--map FILE`, skeletons/maps/*.toml), checked key by key.

Every file is checked before use, so a wrong type or a bad regular expression is one
`JointMapError` naming the file and the key (`solver.joints.knee.reach_deg`), never a
`re.error` or `ValueError` from deep inside. The schema (also written at the top of
skeletons/maps/cmu.toml):

    name, description   strings
    namespace           a regular expression (the "<namespace>:" prefix of the rig's names)
    known               a joint name or a list of names
    extends             the name of a bundled map
    [roles]             role = "joint name" or a non-empty list of names
    [target]            role = "MJCF body name"; [target.effectors] effector = "site or body";
                        [target.solver.joints.<joint>] reach_deg = [lo, hi] (degrees),
                        comfort_m = d (metres, >= 0)
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

from ..errors import JointMapError

TOP_KEYS = ("name", "description", "namespace", "known", "extends", "roles", "target")
SOLVER_KEYS = ("joints",)
SOLVER_JOINT_KEYS = ("reach_deg", "comfort_m")


def _fail(where: str, key: str, expected: str, value) -> JointMapError:
    return JointMapError(f"{where}: {key} must be {expected}, got {value!r}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _names(where: str, key: str, value) -> None:
    ok = isinstance(value, str) or (isinstance(value, list) and value and all(isinstance(v, str) for v in value))
    if not ok:
        raise JointMapError(f"{where}: {key}: expected a joint name or a list of names, got {value!r}")


def _table(where: str, key: str, value) -> Mapping:
    if not isinstance(value, Mapping):
        raise _fail(where, key, "a table", value)
    return value


def _unknown(where: str, key: str, table: Mapping, valid) -> None:
    extra = sorted(set(table) - set(valid))
    if extra:
        label = f"{key}: unknown key(s)" if key else "unknown key(s)"
        raise JointMapError(f"{where}: {label} {', '.join(extra)}; valid: {', '.join(valid)}")


def check_solver(where: str, solver, prefix: str = "target.solver") -> None:
    """Types of a `[solver]` table (ranges against the model are checked when it is applied)."""
    solver = _table(where, prefix, solver)
    _unknown(where, prefix, solver, SOLVER_KEYS)
    joints = _table(where, f"{prefix}.joints", solver.get("joints", {}))
    for joint, spec in joints.items():
        key = f"{prefix}.joints.{joint}"
        spec = _table(where, key, spec)
        _unknown(where, key, spec, SOLVER_JOINT_KEYS)
        if "reach_deg" in spec:
            window = spec["reach_deg"]
            if not (isinstance(window, list) and len(window) == 2 and all(_is_number(v) for v in window)):
                raise _fail(where, f"{key}.reach_deg", "[lo, hi] in degrees", window)
        if "comfort_m" in spec and not (_is_number(spec["comfort_m"]) and spec["comfort_m"] >= 0):
            raise _fail(where, f"{key}.comfort_m", "a distance >= 0 [m]", spec["comfort_m"])


def check_map(data: Mapping, where: str, roles: tuple[str, ...], effectors: tuple[str, ...]) -> None:
    """Raise `JointMapError` naming the first key of `data` that breaks the schema."""
    _unknown(where, "", data, TOP_KEYS)
    for key in ("name", "description", "extends"):
        if key in data and not isinstance(data[key], str):
            raise _fail(where, key, "a string", data[key])
    if "namespace" in data:
        if not isinstance(data["namespace"], str):
            raise _fail(where, "namespace", "a regular expression string", data["namespace"])
        try:
            re.compile(data["namespace"])
        except re.error as exc:
            raise JointMapError(
                f"{where}: namespace is not a valid regular expression ({exc}): {data['namespace']!r}"
            ) from None
    if "known" in data:
        _names(where, "known", data["known"])
    table = _table(where, "[roles]", data.get("roles", {}))
    if set(table) - set(roles):
        raise JointMapError(
            f"{where}: unknown role(s) {', '.join(sorted(set(table) - set(roles)))}; valid roles: {', '.join(roles)}"
        )
    for role, value in table.items():
        _names(where, f"roles.{role}", value)
    target = _table(where, "[target]", data.get("target", {}))
    _unknown(where, "[target]", target, roles + ("effectors", "solver"))
    for role, value in target.items():
        if role in roles and not isinstance(value, str):
            raise _fail(where, f"target.{role}", "an MJCF body name", value)
    found = _table(where, "target.effectors", target.get("effectors", {}))
    _unknown(where, "target.effectors", found, effectors)
    for name, value in found.items():
        if not isinstance(value, str):
            raise _fail(where, f"target.effectors.{name}", "a site or body name", value)
    if "solver" in target:
        check_solver(where, target["solver"])
