"""Joint maps: which source joint and which target body sit at each anatomical joint.

Both sides are named through one vocabulary of ROLES. A role names the joint LOCATED AT an
anatomical joint: on a source skeleton the joint whose origin is there (the hip: CMU
"LeftUpLeg", Bandai "UpperLeg_L"), on a target MJCF the body whose frame origin is there (the
hip: "left_thigh"). A target role maps to a body, whether or not that body carries a joint (a
hand without wrist hinges still takes the wrist role). `chest` is the spine joint the neck and
the collars hang from, `spine` the one below it.

Source roles are inferred for any humanoid skeleton from its tree, first pose and names
(`retarget.roles.source`); a `--map` TOML file (schema in skeletons/maps/cmu.toml) only states
what differs, and the named conventions under `skeletons/maps/` label a clip whose names they
fit. Target roles come from a
sidecar `<mjcf stem>.toml` (schema in skeletons/humanoid.toml) or, for a model without one, are
guessed from body names and the tree's structure.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .errors import JointMapError
from .kinematics import forward_kinematics
from .mjcf import KinematicTree
from .resources import skeletons_dir
from .roles.mapfile import check_map
from .roles.names import split_name
from .roles.source import InferenceError, InferredRoles, infer_roles
from .roles.words import suggested_parts
from .skeleton import Motion, Skeleton

SIDES = ("left", "right")
CENTRE_ROLES = ("pelvis", "spine", "chest", "neck", "head")
LIMB_PARTS = ("hip", "knee", "ankle", "toe", "collar", "shoulder", "elbow", "wrist")
ROLES = CENTRE_ROLES + tuple(f"{side}_{part}" for side in SIDES for part in LIMB_PARTS)
REQUIRED_ROLES = ("pelvis", "head") + tuple(
    f"{side}_{part}" for side in SIDES for part in ("hip", "knee", "ankle", "shoulder", "elbow", "wrist")
)
# The chest claims the topmost spine joint before the spine role sees the rest.
_RESOLVE_ORDER = ("pelvis", "chest", "spine", "neck", "head") + ROLES[len(CENTRE_ROLES) :]

EFFECTORS = (
    "left_foot_heel",
    "left_foot_toe",
    "right_foot_heel",
    "right_foot_toe",
    "left_foot",
    "right_foot",
    "left_hand",
    "right_hand",
    "head",
)


def _frozen(mapping: Mapping) -> Mapping:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True)
class SourceMap:
    """A source convention resolved against one clip.

    roles: role -> source joint name present in the clip (optional roles the clip lacks are absent).
    evidence: role -> what the role was inferred from ("map file" for roles a --map file set).
    unsure: roles the inference is not sure of. warnings: notes for the user (mirrored names).
    """

    name: str
    path: str
    roles: Mapping[str, str]
    evidence: Mapping[str, str] = field(default_factory=dict)
    unsure: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_role_names(self.roles, self.path or self.name)
        object.__setattr__(self, "roles", _frozen(self.roles))
        object.__setattr__(self, "evidence", _frozen(self.evidence))
        object.__setattr__(self, "unsure", tuple(self.unsure))
        object.__setattr__(self, "warnings", tuple(self.warnings))


@dataclass(frozen=True)
class TargetMap:
    """Roles, effectors and solver hints of one target model.

    roles: role -> body name. effectors: effector name -> site name (or body name).
    solver: the raw `[solver]` table (see skeletons/humanoid.toml for its schema).
    path: the TOML that amended the inferred table last, "" when it is all inferred (then
        `guessed` is True).
    points: effector name -> (body name, (3,) point in the body frame [m]): where head and
        hands are tracked (a sidecar's site, else inferred, see `retarget.roles.target`).
    evidence: role or effector -> where it came from ("inferred: ...", "sidecar PATH", ...).
    joints: role -> the joints of its chain (inferred roles only).
    """

    name: str
    path: str
    roles: Mapping[str, str]
    effectors: Mapping[str, str] = field(default_factory=dict)
    solver: Mapping = field(default_factory=dict)
    guessed: bool = False
    points: Mapping[str, tuple] = field(default_factory=dict)
    evidence: Mapping[str, str] = field(default_factory=dict)
    joints: Mapping[str, tuple] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = self.path or self.name
        _check_role_names(self.roles, where)
        unknown = sorted(set(self.effectors) - set(EFFECTORS))
        if unknown:
            raise JointMapError(f"{where}: unknown effector(s) {', '.join(unknown)}; valid: {', '.join(EFFECTORS)}")
        object.__setattr__(self, "roles", _frozen(self.roles))
        object.__setattr__(self, "effectors", _frozen(self.effectors))
        object.__setattr__(self, "solver", _frozen(self.solver))
        object.__setattr__(self, "points", _frozen(self.points))
        object.__setattr__(self, "evidence", _frozen(self.evidence))
        object.__setattr__(self, "joints", _frozen(self.joints))


def _check_role_names(roles: Mapping[str, str], where: str) -> None:
    unknown = sorted(set(roles) - set(ROLES))
    if unknown:
        raise JointMapError(f"{where}: unknown role(s) {', '.join(unknown)}; valid roles: {', '.join(ROLES)}")


# ------------------------------------------------------------------------- convention files


@dataclass(frozen=True)
class Convention:
    """A naming convention as written in its TOML file (before meeting a clip).

    roles: role -> candidate joint names, first present wins (with those of the map it extends).
    known: other typical joint names.
    namespace: regex for the "<namespace>:" prefix of the convention's names ("" for none).
    target: role -> target body name from a user file's `[target]` table (else empty).
    """

    name: str
    path: str
    description: str
    roles: Mapping[str, tuple[str, ...]]
    known: tuple[str, ...] = ()
    namespace: str = ""
    target: Mapping = field(default_factory=dict)
    stated: tuple[str, ...] = ()  # roles the file itself states (not inherited through `extends`)


def _read_toml(path: Path) -> dict:
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except FileNotFoundError:
        raise JointMapError(f"{path}: no such joint map file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise JointMapError(f"{path}: not a valid TOML joint map: {exc}") from None
    except OSError as exc:
        raise JointMapError(f"{path}: cannot read the joint map: {exc.strerror}") from None


def _names_of(value, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        return (value,)
    if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        return tuple(value)
    raise JointMapError(f"{where}: expected a joint name or a list of names, got {value!r}")


def load_convention(path: str | Path) -> Convention:
    """Read a map TOML file (schema in skeletons/maps/cmu.toml, checked by retarget.roles.mapfile).

    `roles` holds the file's own roles over those of the map it `extends`; `own_roles` (in
    `Convention.stated`) only the file's.
    """
    path = Path(path)
    data = _read_toml(path)
    check_map(data, str(path), ROLES, EFFECTORS)
    own = {role: _names_of(value, f"{path}: roles.{role}") for role, value in data.get("roles", {}).items()}
    roles = dict(own)
    base = data.get("extends")
    if base is not None:
        inherited = _builtin_by_name(str(base), str(path))
        roles = {**inherited.roles, **roles}
    known = data.get("known", [])
    return Convention(
        name=str(data.get("name", path.stem)),
        path=str(path),
        description=str(data.get("description", "")),
        roles=_frozen(roles),
        known=_names_of(known, f"{path}: known") if known else (),
        namespace=str(data.get("namespace", "")),
        target=_frozen(data.get("target", {})),
        stated=tuple(own),
    )


def builtin_conventions() -> tuple[Convention, ...]:
    """The conventions shipped in skeletons/maps/, sorted by name."""
    return tuple(sorted((load_convention(p) for p in (skeletons_dir() / "maps").glob("*.toml")), key=lambda c: c.name))


def _builtin_by_name(name: str, where: str) -> Convention:
    conventions = builtin_conventions()
    for convention in conventions:
        if convention.name == name:
            return convention
    raise JointMapError(
        f"{where}: extends unknown map {name!r}; built-in maps: {', '.join(c.name for c in conventions)}"
    )


# ------------------------------------------------------------------------- source side


def _plain(name: str) -> str:
    """A joint name without its "namespace:" prefix, lower case: "mixamorig1:Hips" -> "hips"."""
    return name.rsplit(":", 1)[-1].strip().lower()


@dataclass(frozen=True)
class _Match:
    roles: dict[str, str]
    score: tuple[int, ...]
    missing: tuple[str, ...]


def _match(convention: Convention, joint_names: Sequence[str]) -> _Match:
    by_plain: dict[str, list[str]] = {}
    for name in joint_names:
        by_plain.setdefault(_plain(name), []).append(name)
    present = set(joint_names)
    claimed: set[str] = set()
    roles: dict[str, str] = {}
    for role in _RESOLVE_ORDER:
        for candidate in convention.roles.get(role, ()):
            options = [candidate] if candidate in present else by_plain.get(_plain(candidate), [])
            free = [n for n in options if n not in claimed]
            if free:
                roles[role] = free[0]
                claimed.add(free[0])
                break
    missing = tuple(r for r in REQUIRED_ROLES if r not in roles)
    known = {_plain(n) for n in convention.known}
    recognised = claimed | {n for n in joint_names if _plain(n) in known}
    namespace_hits = 0
    if convention.namespace:
        pattern = re.compile(convention.namespace)
        namespace_hits = sum(1 for n in joint_names if ":" in n and pattern.fullmatch(n.rsplit(":", 1)[0]))
    score = (int(not missing), len(roles), namespace_hits, len(recognised))
    return _Match({r: roles[r] for r in ROLES if r in roles}, score, missing)


def detect_source_map(joint_names: Sequence[str]) -> SourceMap | None:
    """The built-in convention that fits `joint_names` best, or None when none maps every required role.

    Ranking: all REQUIRED_ROLES resolved, then the number of roles resolved, then names carrying
    the convention's namespace, then the clip joints the convention recognises; ties go to the
    first name in alphabetical order.
    """
    best: tuple[tuple[int, ...], Convention, _Match] | None = None
    for convention in builtin_conventions():
        match = _match(convention, joint_names)
        if match.missing:
            continue
        if best is None or match.score > best[0]:
            best = (match.score, convention, match)
    if best is None:
        return None
    _, convention, match = best
    return SourceMap(convention.name, convention.path, match.roles)


def first_pose(source: Motion | Skeleton) -> tuple[Skeleton, np.ndarray]:
    """(skeleton, (J, 3) world positions [m], Z-up) of the first frame, or of the rest pose."""
    if isinstance(source, Skeleton):
        motion = Motion(source, 1.0, np.zeros((1, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (1, source.num_joints, 1)))
    else:
        local = None if source.local_translations is None else source.local_translations[:1]
        motion = Motion(source.skeleton, source.fps, source.root_translation[:1], source.local_rotations[:1], local)
    return motion.skeleton, forward_kinematics(motion)[0][0]


def infer_source_map(source: Motion | Skeleton) -> InferredRoles:
    """Roles of a clip's skeleton from its tree, first frame (or rest pose) and names.

    Raises `JointMapError` (listing the joints) when the tree shows no humanoid.
    """
    skeleton, positions = first_pose(source)
    try:
        return infer_roles(skeleton.names, skeleton.parents, positions, skeleton.end_site)
    except InferenceError as exc:
        raise JointMapError(
            f"cannot infer the roles of this skeleton: {exc}; {_write_a_map_hint()}", found=skeleton.names
        ) from None


def _write_a_map_hint() -> str:
    return (
        f"write a map with `retarget map CLIP -o map.toml` (schema: "
        f"{skeletons_dir() / 'maps' / 'cmu.toml'}) and pass it with --map FILE"
    )


def _convention_name(roles: Mapping[str, str], names: Sequence[str]) -> str:
    """The bundled convention whose names give exactly `roles`, else "inferred"."""
    for convention in builtin_conventions():
        match = _match(convention, names)
        if not match.missing and match.roles == dict(roles):
            return convention.name
    return "inferred"


def _amend_source_roles(
    roles: dict[str, str], evidence: dict[str, str], convention: Convention, names: Sequence[str]
) -> None:
    """Apply the roles a map file states (and those it extends) over the inferred ones."""
    match = _match(convention, names).roles
    for role in convention.stated:
        if role not in match:
            raise JointMapError(
                f"{convention.path}: roles.{role} names "
                f"{' or '.join(map(repr, convention.roles[role]))}, not a joint of "
                f"the clip",
                found=names,
            )
    for role, joint in match.items():
        if role in convention.stated or role not in roles:
            roles[role] = joint
            evidence[role] = (
                f"map file {convention.path}"
                if role in convention.stated
                else f"map {convention.name} (extended by {convention.path})"
            )
    # One joint, one role: a role the file moved elsewhere frees the inferred owner.
    for role in list(roles):
        if role not in convention.stated and roles[role] in {match[r] for r in convention.stated}:
            del roles[role]
            evidence.pop(role, None)


def role_candidates(role: str, names: Sequence[str]) -> tuple[str, ...]:
    """Joints whose names suggest `role` (its part, on its side or on none)."""
    side, part = role.split("_", 1) if role.startswith(SIDES) else (None, role)
    return tuple(
        n for n in names if part in suggested_parts(n) and (side is None or split_name(n).side in (side, None))
    )


def missing_roles_message(missing: Sequence[str], names: Sequence[str], where: str = "") -> str:
    """The error text for required roles without a joint: candidates and the TOML lines to add."""
    lines = ["[roles]"]
    parts = []
    for role in missing:
        candidates = role_candidates(role, names)
        parts.append(f"{role} (candidates considered: {', '.join(candidates) or 'none by name'})")
        lines.append(f'{role} = "{candidates[0] if candidates else "JOINT_NAME"}"')
    lines_text = "; ".join(f"'{line}'" for line in lines)
    return (
        f"{where + ': ' if where else ''}no joint for required role(s) {', '.join(parts)}; add "
        f"these TOML lines to a map file and pass it with --map FILE: {lines_text}"
    )


def resolve_source_map(source: Motion | Skeleton | Sequence[str], map_path: str | Path | None = None) -> SourceMap:
    """The source map of a clip: inferred roles, amended by the map file at `map_path`.

    `source` is the clip's Motion (first frame used) or Skeleton (rest pose). Given only joint
    names, there is no tree to infer from: the bundled convention that fits the names is used
    (or the map file alone). Raises `JointMapError` naming the required roles that cannot be
    mapped, the candidates considered and the TOML lines to add.
    """
    convention = load_convention(map_path) if map_path is not None else None
    if isinstance(source, (Motion, Skeleton)):
        names = list(source.skeleton.names if isinstance(source, Motion) else source.names)
        try:
            inferred = infer_source_map(source)
        except JointMapError:
            if convention is None and detect_source_map(names) is None:
                raise
            inferred = None
    else:
        names, inferred = list(source), None
    if inferred is not None:
        roles = inferred.roles
        evidence = {role: guess.evidence for role, guess in inferred.guesses.items()}
        unsure, warnings, name = inferred.unsure, inferred.warnings, _convention_name(roles, names)
    else:
        found = None if convention is not None else detect_source_map(names)
        if convention is None and found is None:
            closest = max(builtin_conventions(), key=lambda c: _match(c, names).score)
            missing = _match(closest, names).missing
            raise JointMapError(
                f"no built-in joint map ({', '.join(c.name for c in builtin_conventions())}) fits the "
                f"names; the closest, {closest.name}, lacks {_describe_missing(closest, missing)}; "
                f"{_write_a_map_hint()}",
                found=names,
            )
        roles = dict(found.roles) if found else {}
        evidence = {role: f"names of map {found.name}" for role in roles} if found else {}
        unsure, warnings, name = (), (), found.name if found else ""
    path = ""
    if convention is not None:
        roles, evidence = dict(roles), dict(evidence)
        _amend_source_roles(roles, evidence, convention, names)
        name, path = convention.name, convention.path
        unsure = tuple(r for r in unsure if r in roles and r not in convention.stated)
    unmapped = [role for role in REQUIRED_ROLES if role not in roles]
    if unmapped:
        raise JointMapError(missing_roles_message(unmapped, names, path), found=names)
    ordered = {role: roles[role] for role in ROLES if role in roles}
    return SourceMap(name, path, ordered, {r: evidence.get(r, "") for r in ordered}, unsure, warnings)


def _describe_missing(convention: Convention, missing: Iterable[str]) -> str:
    parts = []
    for role in missing:
        names = convention.roles.get(role)
        parts.append(f"{role} ({' or '.join(names)})" if names else role)
    return ", ".join(parts)


# ------------------------------------------------------------------------- target side

#: Roles a target must have: the legs carry the motion (arms, head and trunk are optional: a
#: robot may have no arms, no head body, no wrist).
TARGET_REQUIRED_ROLES = ("pelvis",) + tuple(f"{side}_{part}" for side in SIDES for part in ("hip", "knee", "ankle"))
#: Effectors tracked at a point of a body (see `TargetMap.points`).
POINT_EFFECTORS = ("head", "left_hand", "right_hand")


def load_target_map(tree: KinematicTree, map_path: str | Path | None = None, model=None) -> TargetMap:
    """Roles of the target model `tree`: inferred from the model, then amended.

    The table is inferred from the model's structure, geometry and names
    (`retarget.roles.target`; from body names alone when the model has no geoms), then amended,
    in this order, by the sidecar `<model stem>.toml` beside the model file (else
    `skeletons/<stem>.toml` when its bodies all exist in this model), then by the `[target]`
    table of the user map file at `map_path`. An amending table names only the roles it changes;
    `role = ""` removes a role. `model`: the compiled `mujoco.MjModel` (loaded from
    `tree.model_path` when None). Raises `JointMapError` listing the bodies when a required role
    has no body.
    """
    model_path = Path(tree.model_path) if tree.model_path else None
    stem = model_path.stem if model_path else "model"
    roles, evidence, joints, points = _inferred(tree, model)
    target = TargetMap(
        stem, "", roles, guess_effectors(tree, roles), {}, guessed=True, evidence=evidence, joints=joints, points=points
    )
    if model_path is not None:
        beside = model_path.with_suffix(".toml")
        if beside.is_file():
            target = _amend_target_map(target, read_sidecar(beside, stem))
        else:
            bundled = skeletons_dir() / f"{stem}.toml"
            if bundled.is_file():
                sidecar = read_sidecar(bundled, stem)
                if all(body in tree.body_names for body in sidecar.roles.values() if body):
                    target = _amend_target_map(target, sidecar)
    if map_path is not None:
        convention = load_convention(map_path)
        if convention.target:
            table = dict(convention.target)
            effectors = table.pop("effectors", {})
            solver = table.pop("solver", {})
            target = _amend_target_map(target, TargetMap(convention.name, str(map_path), table, effectors, solver))
    return _checked(tree, _with_points(tree, target))


def _inferred(tree: KinematicTree, model) -> tuple[dict, dict, dict, dict]:
    """(roles, evidence, joints, points) inferred from the model, else guessed from names."""
    from .errors import ModelError
    from .roles.target import infer_target_roles

    if model is None and tree.model_path:
        model = tree.model  # the tree's own compiled model (prepared as it was loaded)
    if model is None and tree.model_path:
        from .mjcf import load_model

        try:
            model = load_model(tree.model_path)
        except ModelError:
            model = None
    if model is not None:
        try:
            found = infer_target_roles(model)
        except ModelError:
            found = None
        if found is not None and all(b in tree.body_names for b in found.roles.values()):
            points = {name: (p.body, tuple(p.point)) for name, p in found.points.items()}
            evidence = {role: f"inferred: {why}" for role, why in found.evidence.items()}
            evidence.update({name: f"inferred: {p.evidence}" for name, p in found.points.items()})
            roles = dict(found.roles)
            # Names fill the limb roles the structure left open (a body nothing else claimed); the
            # trunk is the structure's alone (a robot's "torso" link at the waist is no chest).
            for role, body in _guess_by_names(tree).items():
                if role not in CENTRE_ROLES and role not in roles and body not in roles.values():
                    roles[role] = body
                    evidence[role] = "guessed from body names"
            roles = {r: roles[r] for r in ROLES if r in roles}
            return roles, evidence, {r: tuple(j) for r, j in found.joints.items()}, points
    roles = _guess_by_names(tree)
    return roles, {role: "guessed from body names" for role in roles}, {}, {}


def _amend_target_map(base: TargetMap, table: TargetMap) -> TargetMap:
    """`base` with the roles, effectors and solver hints `table` gives ("" removes a role)."""
    roles = dict(base.roles)
    evidence = dict(base.evidence)
    for role, body in table.roles.items():
        if body == "":
            roles.pop(role, None)
            evidence.pop(role, None)
        else:
            roles[role] = body
            evidence[role] = f"given in {table.path}"
    effectors = {**base.effectors, **table.effectors}
    points = {k: v for k, v in base.points.items() if k not in table.effectors}
    evidence.update({name: f"given in {table.path}" for name in table.effectors})
    solver = {**base.solver, **table.solver}
    ordered = {r: roles[r] for r in ROLES if r in roles}
    return TargetMap(
        table.name,
        table.path,
        ordered,
        effectors,
        solver,
        guessed=False,
        points=points,
        evidence=evidence,
        joints={r: j for r, j in base.joints.items() if roles.get(r) == base.roles.get(r)},
    )


def _with_points(tree: KinematicTree, target: TargetMap) -> TargetMap:
    """Resolve every point effector: a given site or body, the inferred point, else the role body."""
    points = dict(target.points)
    fallback = {"head": "head", "left_hand": "left_wrist", "right_hand": "right_wrist"}
    frames = set(tree.body_names[1:]) | set(tree.site_names)
    for name in POINT_EFFECTORS:
        frame = target.effectors.get(name)
        given = target.evidence.get(name, "").startswith("given")
        if frame is not None and frame in frames and (given or name not in points):
            body, point = effector_anchor(tree, frame)
            points[name] = (tree.body_names[body], tuple(float(v) for v in point))
        elif name not in points and fallback[name] in target.roles:
            points[name] = (target.roles[fallback[name]], (0.0, 0.0, 0.0))
    return TargetMap(
        target.name,
        target.path,
        target.roles,
        target.effectors,
        target.solver,
        target.guessed,
        points=points,
        evidence=target.evidence,
        joints=target.joints,
    )


def read_sidecar(path: str | Path, stem: str | None = None) -> TargetMap:
    """The `[roles]`, `[effectors]` and `[solver]` tables of a target's sidecar TOML (schema in
    skeletons/humanoid.toml), checked; raises `JointMapError` naming the file when it cannot be
    read or a table is not one. `stem`: the name when the file gives none (default: its stem)."""
    path = Path(path)
    stem = path.stem if stem is None else stem
    data = _read_toml(path)
    tables = {key: data.get(key, {}) for key in ("roles", "effectors", "solver")}
    for key, table in tables.items():
        if not isinstance(table, dict):
            raise JointMapError(f"{path}: [{key}] must be a table")
    return TargetMap(str(data.get("name", stem)), str(path), tables["roles"], tables["effectors"], tables["solver"])


def _checked(tree: KinematicTree, target: TargetMap) -> TargetMap:
    where = target.path or f"{target.name} (roles inferred from the model)"
    bodies = tree.body_names[1:]
    listed = ", ".join(bodies)
    wrong = {role: body for role, body in target.roles.items() if body not in bodies}
    if wrong:
        shown = ", ".join(f"{role} = {body!r}" for role, body in wrong.items())
        raise JointMapError(f"{where}: no such body for {shown}; bodies in the model: {listed}")
    missing = [role for role in TARGET_REQUIRED_ROLES if role not in target.roles]
    if missing:
        raise JointMapError(
            f"{where}: no body for required role(s) {', '.join(missing)}; bodies in "
            f"the model: {listed}; add a [target] table to a --map file"
        )
    frames = set(bodies) | set(tree.site_names)
    bad = {name: frame for name, frame in target.effectors.items() if frame not in frames}
    if bad:
        shown = ", ".join(f"{name} = {frame!r}" for name, frame in bad.items())
        raise JointMapError(
            f"{where}: effector(s) {shown} name neither a site nor a body; sites: "
            f"{', '.join(tree.site_names) or '(none)'}"
        )
    _check_solver(tree, target.solver, where)
    return target


def _check_solver(tree: KinematicTree, solver: Mapping, where: str) -> None:
    joints = solver.get("joints", {})
    if not isinstance(joints, Mapping):
        raise JointMapError(f"{where}: [solver.joints] must be a table of joint = {{ ... }}")
    for joint, spec in joints.items():
        if joint not in tree.joint_names:
            raise JointMapError(
                f"{where}: solver.joints names unknown joint {joint!r}; joints: {', '.join(tree.joint_names)}"
            )
        index = tree.joint_names.index(joint)
        limits = np.degrees(tree.jnt_range[index]) if tree.jnt_limited[index] else np.array([-np.inf, np.inf])
        here = f"{where}: solver.joints.{joint}"
        _window(spec, "reach_deg", limits, here)
        unknown = sorted(set(spec) - set(SOLVER_JOINT_KEYS))
        if unknown:
            raise JointMapError(f"{here}: unknown key(s) {', '.join(unknown)}; valid: {', '.join(SOLVER_JOINT_KEYS)}")
        comfort = spec.get("comfort_m")
        if comfort is not None and not (isinstance(comfort, (int, float)) and np.isfinite(comfort) and comfort >= 0):
            raise JointMapError(f"{here}: comfort_m must be a distance >= 0 [m], got {comfort!r}")


#: Keys of a `[solver.joints]` entry (see skeletons/humanoid.toml).
SOLVER_JOINT_KEYS = ("reach_deg", "comfort_m")


def _window(spec, key: str, outer: np.ndarray, where: str) -> np.ndarray:
    if not isinstance(spec, Mapping):
        raise JointMapError(f"{where}: expected a table with {' / '.join(SOLVER_JOINT_KEYS)}")
    value = spec.get(key)
    if value is None:
        return outer
    window = np.asarray(value, dtype=float) if isinstance(value, list) else np.array([])
    tol = 1e-9
    if window.shape != (2,) or not window[0] <= window[1] or window[0] < outer[0] - tol or window[1] > outer[1] + tol:
        raise JointMapError(
            f"{where}: {key} must be [lo, hi] degrees with lo <= hi inside "
            f"[{outer[0]:.6g}, {outer[1]:.6g}], got {value!r}"
        )
    return window


# ------------------------------------------------------------------------- guessing targets

_NOISE_TOKENS = {"link", "body", "bone", "jnt", "joint", "frame", "mesh", "geom"}
# Per role, patterns in priority order, searched in the body name with side and noise tokens
# removed and the rest joined in lower case ("upper_arm_left" -> "upperarm").
_PATTERNS: dict[str, tuple[str, ...]] = {
    "pelvis": (r"pelvis", r"^hips?$", r"^(root|base)$"),
    "chest": (r"chest|thorax|upperback|ribcage", r"torso|trunk", r"^spine\d*$"),
    "spine": (r"abdomen|waist|lumbar|lowerback|belly|^spine\d*$",),
    "neck": (r"neck",),
    "head": (r"head|skull",),
    "hip": (r"thigh|upperleg|upleg|femur", r"hip"),
    "knee": (r"shin|calf|lowerleg|lowleg|knee|tibia|shank", r"^leg$"),
    "ankle": (r"foot|ankle",),
    "toe": (r"toe",),
    "collar": (r"clavicle|collar|scapula",),
    "shoulder": (r"upperarm|uparm|humerus", r"shoulder", r"^arm$"),
    "elbow": (r"forearm|lowerarm|lowarm|elbow|radius|ulna",),
    "wrist": (r"hand|palm", r"wrist"),
}
_CHAINS = (("hip", "knee", "ankle"), ("shoulder", "elbow", "wrist"))


def _split_name(name: str) -> tuple[str | None, str]:
    """(side or None, stem) of a body name, side and words from `roles.names.split_name`, the
    noise words dropped: "thigh_right" -> ("right", "thigh"), "LThigh" -> ("left", "thigh"),
    "upper_arm_left" -> ("left", "upperarm")."""
    split = split_name(name)
    return split.side, "".join(w for w in split.words if w not in _NOISE_TOKENS)


def guess_target_roles(tree: KinematicTree) -> dict[str, str]:
    """Roles inferred from the model file of `tree` (see `retarget.roles.target`), else from names."""
    return _inferred(tree, None)[0]


def _guess_by_names(tree: KinematicTree) -> dict[str, str]:
    """Roles of a model from body names and the tree's structure alone (no geometry).

    Names: side and words from `roles.names.split_name` (left/right/l/r tokens as prefix, suffix,
    camel case or glued: `lthigh`), part from keywords
    (thigh/upper_leg/hip, shin/calf/knee, foot/ankle, upper_arm/shoulder, forearm/elbow,
    hand/wrist, torso/chest, waist/abdomen/spine, neck, head, pelvis/hips/root). Of several
    matching bodies the one nearest the root wins, descending while exactly one child also matches
    (hip_pitch -> hip_roll -> hip_yaw). Structure: the pelvis falls back to the free-joint body; a
    limb role left unnamed between two named ones takes the body on the path between them; a
    missing wrist takes the elbow's only child.
    """
    depth = tree.depths()
    split = [_split_name(name) for name in tree.body_names]
    claimed: set[int] = set()
    roles: dict[str, int] = {}

    def pick(role: str, side: str | None, part: str) -> None:
        for pattern in _PATTERNS[part]:
            found = [
                b
                for b in range(1, tree.num_bodies)
                if b not in claimed and split[b][0] == side and re.search(pattern, split[b][1])
            ]
            if not found:
                continue
            if part == "spine":  # the lowest of several spine bodies; the chest took the highest
                body = min(found, key=lambda b: depth[b])
            elif part == "chest" and pattern == _PATTERNS["chest"][-1]:
                body = max(found, key=lambda b: depth[b])
            else:
                body = min(found, key=lambda b: depth[b])
                while True:
                    below = [c for c in tree.children(body) if c in found]
                    if len(below) != 1:
                        break
                    body = below[0]
            roles[role] = body
            claimed.add(body)
            return

    for role in ("pelvis", "chest", "spine", "neck", "head"):
        pick(role, None, role)
    for side in SIDES:
        for part in LIMB_PARTS:
            pick(f"{side}_{part}", side, part)

    if "pelvis" not in roles:
        free = tree.root_free_joint()
        root = int(tree.jnt_body[free]) if free is not None else (1 if tree.num_bodies > 1 else None)
        if root is not None and root not in claimed:
            roles["pelvis"] = root
    for side in SIDES:
        for chain in _CHAINS:
            _fill_chain(tree, roles, [f"{side}_{part}" for part in chain])
    return {role: tree.body_names[roles[role]] for role in ROLES if role in roles}


def _fill_chain(tree: KinematicTree, roles: dict[str, int], chain: list[str]) -> None:
    taken = set(roles.values())
    first, middle, last = chain
    if middle not in roles and first in roles and last in roles:
        path = []
        body = int(tree.body_parent[roles[last]])
        while body > 0 and body != roles[first]:
            path.append(body)
            body = int(tree.body_parent[body])
        free = [b for b in path if b not in taken]
        if body == roles[first] and free:
            roles[middle] = free[-1]  # the body right below `first` on the way to `last`
            taken.add(free[-1])
    if last not in roles and middle in roles:
        below = [c for c in tree.children(roles[middle]) if c not in taken]
        if len(below) == 1:
            roles[last] = below[0]


def guess_effectors(tree: KinematicTree, roles: Mapping[str, str]) -> dict[str, str]:
    """Effectors of a model without sidecar: sites named heel/toe/hand/palm/head, else role bodies."""
    sites = [(_split_name(name), name) for name in tree.site_names]

    def site_like(side: str | None, pattern: str, body: str | None) -> str | None:
        for (site_side, stem), name in sites:
            owner = tree.body_names[tree.site_body[tree.site_names.index(name)]]
            if site_side == side and re.search(pattern, stem) and (body is None or _within(tree, body, owner)):
                return name
        return None

    effectors: dict[str, str] = {}
    for side in SIDES:
        ankle, wrist = roles.get(f"{side}_ankle"), roles.get(f"{side}_wrist")
        if ankle:
            effectors[f"{side}_foot"] = ankle
            for kind in ("heel", "toe"):
                site = site_like(side, kind, ankle)
                if site:
                    effectors[f"{side}_foot_{kind}"] = site
        if wrist:
            effectors[f"{side}_hand"] = site_like(side, r"hand|palm", wrist) or wrist
    if "head" in roles:
        effectors["head"] = (
            site_like(None, r"top|crown|vertex", roles["head"])
            or site_like(None, r"head", roles["head"])
            or roles["head"]
        )
    return effectors


def _within(tree: KinematicTree, ancestor_name: str, body_name: str) -> bool:
    return tree.is_ancestor(tree.body(ancestor_name), tree.body(body_name))


def effector_anchor(tree: KinematicTree, frame: str) -> tuple[int, np.ndarray]:
    """(body index, (3,) point in that body's frame [m]) of an effector's site or body name."""
    if frame in tree.site_names:
        site = tree.site_names.index(frame)
        return int(tree.site_body[site]), np.array(tree.site_pos[site])
    return tree.body(frame), np.zeros(3)
