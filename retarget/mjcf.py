"""Target models: any MJCF compiled through MuJoCo into a kinematic tree of plain arrays.

`KinematicTree` mirrors MuJoCo's compiled model (body 0 is the world body, bodies are in
topological order, joints belong to bodies in order) as plain read-only arrays that are cheap to
hand to compiled kernels, and keeps the `MjModel` it came from: forward kinematics outside the
solver is MuJoCo's own `mj_kinematics`, and a model is compiled once per run.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from .conventions import quat_angle, quat_multiply
from .errors import ModelError, UnknownNameError
from .resources import skeleton_path

FREE, BALL, SLIDE, HINGE = (
    int(mujoco.mjtJoint.mjJNT_FREE),
    int(mujoco.mjtJoint.mjJNT_BALL),
    int(mujoco.mjtJoint.mjJNT_SLIDE),
    int(mujoco.mjtJoint.mjJNT_HINGE),
)
JOINT_TYPE_NAMES = {FREE: "free", BALL: "ball", SLIDE: "slide", HINGE: "hinge"}


# Tree walks over a parent array whose walks end at body 0, the world: `KinematicTree.body_parent`
# (the world's parent -1) or an `MjModel.body_parentid` (the world its own parent); MuJoCo orders
# bodies topologically (a parent before its children). `KinematicTree` has them as methods; these
# serve code that holds only an `MjModel`.


def chain_to_world(parent: np.ndarray, body: int) -> list[int]:
    """[body, parent(body), ..., 0]: the body itself, every body above it and the world.
    (Its ancestors alone: `KinematicTree.ancestors`.)"""
    out = [int(body)]
    while out[-1] > 0:
        out.append(int(parent[out[-1]]))
    return out


def subtree_bodies(parent: np.ndarray, body: int) -> np.ndarray:
    """Ids of `body` and all its descendants, ascending."""
    inside = np.zeros(len(parent), bool)
    inside[body] = True
    for b in range(int(body) + 1, len(parent)):
        inside[b] = inside[parent[b]]
    return np.flatnonzero(inside)


def body_depths(parent: np.ndarray) -> np.ndarray:
    """(B,) int how many bodies lie between each body and the world, itself included: 0 for the
    world, 1 for its children."""
    depth = np.zeros(len(parent), dtype=int)
    for b in range(1, len(parent)):
        depth[b] = depth[parent[b]] + 1
    return depth


def _ro(a, dtype=float) -> np.ndarray:
    out = np.array(a, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """The kinematic part of a compiled MuJoCo model.

    body_names: (B,) body names; index 0 is the world body.
    body_parent: (B,) parent body index (-1 for the world body).
    body_pos: (B, 3) body frame origin in the parent body frame [m].
    body_quat: (B, 4) body frame orientation in the parent body frame (w,x,y,z).
    body_jntadr, body_jntnum: (B,) first joint index and joint count of each body.
    body_mass: (B,) [kg]; body_ipos: (B, 3) centre of mass in the body frame [m].
    joint_names: (J,); jnt_type: (J,) FREE/BALL/SLIDE/HINGE; jnt_body: (J,) owning body.
    jnt_qposadr, jnt_dofadr: (J,) addresses into qpos / qvel.
    jnt_axis: (J, 3) axis in the body frame; jnt_pos: (J, 3) anchor in the body frame [m].
    jnt_range: (J, 2) [rad or m]; jnt_limited: (J,) bool.
    qpos0: (nq,) reference configuration (hinge/slide angles are measured from it).
    model_path: source MJCF path (or "" for a string model); model_sha256: digest of its bytes.
    site_names: (S,) site names; site_body: (S,) owning body; site_pos: (S, 3) [m] and
    site_quat: (S, 4) site frame in the owning body frame (effectors are usually sites).
    model: the compiled `mujoco.MjModel` the arrays were read from (shared, never modified).
    """

    body_names: tuple[str, ...]
    body_parent: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    body_jntadr: np.ndarray
    body_jntnum: np.ndarray
    body_mass: np.ndarray
    body_ipos: np.ndarray
    joint_names: tuple[str, ...]
    jnt_type: np.ndarray
    jnt_body: np.ndarray
    jnt_qposadr: np.ndarray
    jnt_dofadr: np.ndarray
    jnt_axis: np.ndarray
    jnt_pos: np.ndarray
    jnt_range: np.ndarray
    jnt_limited: np.ndarray
    qpos0: np.ndarray
    model_path: str = ""
    model_sha256: str = ""
    site_names: tuple[str, ...] = ()
    site_body: np.ndarray = field(default_factory=lambda: _ro(np.zeros(0), np.int64))
    site_pos: np.ndarray = field(default_factory=lambda: _ro(np.zeros((0, 3))))
    site_quat: np.ndarray = field(default_factory=lambda: _ro(np.zeros((0, 4))))
    model: mujoco.MjModel | None = field(default=None, repr=False)

    @property
    def num_bodies(self) -> int:
        return len(self.body_names)

    @property
    def nq(self) -> int:
        return int(self.qpos0.shape[0])

    def body(self, name: str) -> int:
        """Index of body `name`; raises `UnknownNameError` listing the bodies."""
        try:
            return self.body_names.index(name)
        except ValueError:
            raise UnknownNameError("body", name, self.body_names[1:]) from None

    def joint(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownNameError("joint", name, self.joint_names) from None

    def site(self, name: str) -> int:
        """Index of site `name`; raises `UnknownNameError` listing the sites."""
        try:
            return self.site_names.index(name)
        except ValueError:
            raise UnknownNameError("site", name, self.site_names) from None

    # Tree walks (body 0 is the world; see `chain_to_world` for the arrays' conventions).

    def children(self, body: int) -> list[int]:
        """The bodies whose parent is `body`, ascending."""
        return [int(c) for c in np.flatnonzero(self.body_parent == body)]

    def ancestors(self, body: int) -> list[int]:
        """The bodies above `body`, nearest first, ending with the world 0 (`body` excluded;
        [] for the world)."""
        return chain_to_world(self.body_parent, body)[1:]

    def chain_to_world(self, body: int) -> list[int]:
        """[body, parent(body), ..., 0]: `body` itself, then its ancestors."""
        return chain_to_world(self.body_parent, body)

    def is_ancestor(self, ancestor: int, body: int) -> bool:
        """Whether `ancestor` is `body` or lies above it (the world lies above every body)."""
        return int(ancestor) in chain_to_world(self.body_parent, body)

    def subtree(self, body: int) -> np.ndarray:
        """Ids of `body` and all its descendants, ascending."""
        return subtree_bodies(self.body_parent, body)

    def subtree_mask(self) -> np.ndarray:
        """(B, B) bool: [c, b] is True when body c lies in the subtree of body b (c == b included)."""
        mask = np.zeros((self.num_bodies, self.num_bodies), dtype=bool)
        for c in range(self.num_bodies):
            mask[c, chain_to_world(self.body_parent, c)] = True
        return mask

    def depths(self) -> np.ndarray:
        """(B,) int bodies between each body and the world (see `body_depths`)."""
        return body_depths(self.body_parent)

    def compiled_model(self) -> mujoco.MjModel:
        """The compiled `MjModel`; raises `ModelError` for a tree built without one."""
        if self.model is None:
            raise ModelError(
                "this kinematic tree has no compiled MuJoCo model (build it with KinematicTree.from_model)"
            )
        return self.model

    def root_free_joint(self) -> int | None:
        """Index of the free joint of the first moving body, or None for a fixed-base model."""
        free = np.flatnonzero(self.jnt_type == FREE)
        return int(free[0]) if free.size else None

    @classmethod
    def from_model(cls, model: mujoco.MjModel, model_path: str = "", model_sha256: str = "") -> KinematicTree:
        prefixes = {
            mujoco.mjtObj.mjOBJ_BODY: "body",
            mujoco.mjtObj.mjOBJ_JOINT: "joint",
            mujoco.mjtObj.mjOBJ_SITE: "site",
        }

        def name(obj, i):
            return mujoco.mj_id2name(model, obj, i) or f"{prefixes[obj]}{i}"

        body_names = tuple(name(mujoco.mjtObj.mjOBJ_BODY, i) for i in range(model.nbody))
        joint_names = tuple(name(mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt))
        parent = np.array(model.body_parentid, dtype=np.int64)
        parent[0] = -1
        return cls(
            body_names=body_names,
            body_parent=_ro(parent, np.int64),
            body_pos=_ro(model.body_pos),
            body_quat=_ro(model.body_quat),
            body_jntadr=_ro(model.body_jntadr, np.int64),
            body_jntnum=_ro(model.body_jntnum, np.int64),
            body_mass=_ro(model.body_mass),
            body_ipos=_ro(model.body_ipos),
            joint_names=joint_names,
            jnt_type=_ro(model.jnt_type, np.int64),
            jnt_body=_ro(model.jnt_bodyid, np.int64),
            jnt_qposadr=_ro(model.jnt_qposadr, np.int64),
            jnt_dofadr=_ro(model.jnt_dofadr, np.int64),
            jnt_axis=_ro(model.jnt_axis),
            jnt_pos=_ro(model.jnt_pos),
            jnt_range=_ro(model.jnt_range),
            jnt_limited=_ro(model.jnt_limited, bool),
            qpos0=_ro(model.qpos0),
            model_path=model_path,
            model_sha256=model_sha256,
            site_names=tuple(name(mujoco.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite)),
            site_body=_ro(model.site_bodyid, np.int64),
            site_pos=_ro(model.site_pos),
            site_quat=_ro(model.site_quat),
            model=model,
        )


#: File types a target may be given in (MuJoCo compiles both).
MODEL_SUFFIXES = (".xml", ".mjcf", ".urdf")
#: Up axes a target's rest pose may be given in (`--target-up`); "auto" detects it.
UP_AXES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
_AXIS_VECTORS = {name: np.eye(3)[i // 2] * (1.0 if name[0] == "+" else -1.0) for i, name in enumerate(UP_AXES)}


@dataclass(frozen=True)
class TargetPrep:
    """What loading did to a target model so that the pipeline can use it.

    free_joint_added: the model had no free joint; one was put on its root body (`root_body`).
    up_axis: the rest pose's up axis in the file ("+Z", "+Y", ...); `detected` says whether it
        was detected (True) or given. rotated: the root body was turned so that up is +Z.
    floor_added: a floor plane at z = 0 was added (validation only).
    file_format: "mjcf" or "urdf".
    """

    path: str
    file_format: str
    root_body: str
    free_joint_added: bool
    up_axis: str
    detected: bool
    rotated: bool
    floor_added: bool = False

    def describe(self) -> dict:
        return {
            "free_joint_added": self.free_joint_added,
            "up_axis": self.up_axis,
            "up_detected": self.detected,
            "rotated_upright": self.rotated,
            "floor_added": self.floor_added,
            "file_format": self.file_format,
            "root_body": self.root_body,
        }


def _one_line(exc: Exception) -> str:
    # The compiler's message spans lines ("XML Error: ...\nElement 'joint', line 3"): the CLI
    # prints errors as one line.
    reason = ""
    for line in filter(None, (raw.strip() for raw in str(exc).splitlines())):
        reason += ("" if not reason else " " if reason.endswith(":") else "; ") + line
    return reason


def _check_path(path: Path) -> None:
    if not path.is_file():
        raise ModelError(f"{path}: no such MJCF file (nor URDF)")


def _parse(path: Path) -> mujoco.MjSpec:
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # mujoco raises ValueError with the parser's message
        raise ModelError(f"{path}: MuJoCo could not read it: {_one_line(exc)}") from None
    if path.suffix.lower() == ".urdf":
        _find_urdf_meshes(spec, path)
        # A URDF's root link has no joint to the world: MuJoCo would fuse it into the world body
        # (and its legs with it onto the world); keep it a body to put the free joint on.
        spec.compiler.fusestatic = False
    return spec


def _find_urdf_meshes(spec: mujoco.MjSpec, path: Path) -> None:
    """URDF meshes named `package://robot/meshes/x.stl` or by a relative path: MuJoCo keeps only
    the file name and looks beside the URDF; point each at the file found below the URDF's folder
    (the one nearest the folder when several share a name)."""
    folder = path.resolve().parent
    meshdir = folder / spec.meshdir if spec.meshdir else folder
    for mesh in spec.meshes:
        name = Path(mesh.file.replace("package://", ""))
        if (meshdir / mesh.file).is_file() or not mesh.file:
            continue
        found = sorted(folder.rglob(name.name), key=lambda p: (len(p.parts), str(p)))
        if found:
            mesh.file = str(found[0])


def _compile(spec: mujoco.MjSpec, path: Path) -> mujoco.MjModel:
    try:
        return spec.compile()
    except Exception as exc:
        raise ModelError(f"{path}: MuJoCo could not compile it: {_one_line(exc)}") from None


def _root_body(spec: mujoco.MjSpec, model: mujoco.MjModel, path: Path):
    """The world child carrying the robot: the heaviest subtree with joints."""
    children = [b for b in range(1, model.nbody) if model.body_parentid[b] == 0]
    if not children:
        raise ModelError(f"{path}: the model has no moving body")
    jointed = [b for b in children if model.body_subtreemass[b] > 0 and _subtree_has_joints(model, b)]
    best = max(jointed or children, key=lambda b: model.body_subtreemass[b])
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, best)
    return spec.body(name) if name else None, best


def _subtree_has_joints(model: mujoco.MjModel, root: int) -> bool:
    return bool(np.any(model.body_jntnum[subtree_bodies(model.body_parentid, root)] > 0))


#: Two feet stand apart by at least this share of the body's height (a hip width is ~10 %;
#: fingers and thumb at the end of an arm, the other thing a T-pose ends in, are ~1 % apart).
FEET_APART_FRACTION = 0.05


def detect_up_axis(model: mujoco.MjModel) -> str | None:
    """The rest pose's up axis ("+Z", "+Y", ...) or None when the geometry cannot tell.

    Up is the axis along which one end of the model is two separate feet (the lowest geoms
    belong to two bodies on different branches, standing apart) and the other end is not; of
    several such axes the one with the largest extent wins (a T-pose is as wide as tall: its
    hands end in one arm each).
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    points, owner = _geom_corners(model, data)
    if len(points) == 0:
        return None
    extent = points.max(axis=0) - points.min(axis=0)
    for axis in sorted(range(3), key=lambda a: (-round(float(extent[a]), 3), a != 2)):
        slice_m = 0.05 * extent[axis]
        ends = {}
        for sign in (1.0, -1.0):
            height = sign * points[:, axis]
            low = height <= height.min() + slice_m
            ends[sign] = _feet_apart(model, points[low], owner[low], axis, FEET_APART_FRACTION * extent[axis])
        if ends[1.0] != ends[-1.0]:
            return f"{'+' if ends[1.0] else '-'}{'XYZ'[axis]}"  # feet at the low end of +axis: up is +axis
    return None


def _feet_apart(model: mujoco.MjModel, points: np.ndarray, owner: np.ndarray, axis: int, apart_m: float) -> bool:
    """Whether the points belong to two bodies on different branches at least `apart_m` apart
    across `axis`."""
    across = [i for i in range(3) if i != axis]
    bodies = np.unique(owner)
    centres = {b: points[owner == b][:, across].mean(axis=0) for b in bodies}
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            if _two_branches(model, np.array([a, b])) and np.linalg.norm(centres[a] - centres[b]) >= apart_m:
                return True
    return False


def _geom_corners(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """World corners (N, 3) [m] of the moving geoms' bounding boxes and the body owning each."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    moving = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE
    ]
    points, owner = [], []
    for g in moving:
        local = model.geom_aabb[g, :3] + model.geom_aabb[g, 3:] * signs
        points.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
        owner += [int(model.geom_bodyid[g])] * len(signs)
    if not points:
        return np.zeros((0, 3)), np.zeros(0, int)
    return np.concatenate(points), np.array(owner)


def _two_branches(model: mujoco.MjModel, bodies: np.ndarray) -> bool:
    """Whether two of `bodies` lie on different branches (neither above the other)."""
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            if a not in chain_to_world(model.body_parentid, b) and b not in chain_to_world(model.body_parentid, a):
                return True
    return False


def _upright_rotation(up: str) -> np.ndarray:
    """(3, 3) the smallest rotation taking the axis `up` onto +Z (a half turn about X for -Z)."""
    v = _AXIS_VECTORS[up]
    if v[2] > 0.5:
        return np.eye(3)
    if v[2] < -0.5:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(v, [0.0, 0.0, 1.0])
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * np.pi / 2).as_matrix()


def _has_floor(model: mujoco.MjModel) -> bool:
    planes = (model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE) & (model.geom_bodyid == 0)
    return bool(np.any(planes & ((model.geom_contype != 0) | (model.geom_conaffinity != 0))))


def prepare_target(path: str | Path, up: str | None = None, floor: bool = False) -> tuple[mujoco.MjModel, TargetPrep]:
    """Compile a target (MJCF or URDF) ready to retarget onto.

    A model without a free joint gets one on its root body (a fixed-base file such as dm_control's
    walkers, whose free joint is added in Python, or a URDF); a rest pose whose up axis is not +Z
    (`up`, or detected when None) is turned upright by rotating the root body; `floor` adds a
    floor plane at z = 0 when the model has none (validation steps physics on it).
    Raises `ModelError` naming the file.
    """
    path = Path(path)
    _check_path(path)
    if up is not None and up not in UP_AXES:
        raise UnknownNameError("target up axis", up, UP_AXES)
    spec = _parse(path)
    model = _compile(spec, path)
    root_spec, root = _root_body(spec, model, path)
    free_added = False
    if not np.any(model.jnt_type == FREE):
        if root_spec is None:
            raise ModelError(f"{path}: the root body has no name; name it to let a free joint be added")
        if model.body_jntnum[root] > 0:
            raise ModelError(
                f"{path}: no free joint, and the root body {root_spec.name!r} carries joints "
                f"to the world; add <freejoint/> to a body above them"
            )
        root_spec.add_freejoint()
        for key in spec.keys:  # keyframes gain the new joint's 7 coordinates in front
            if len(key.qpos):
                key.qpos = np.concatenate(
                    [np.asarray(root_spec.pos, float), np.asarray(root_spec.quat, float), np.asarray(key.qpos, float)]
                )
        free_added = True
        model = _compile(spec, path)
    detected = up is None
    if up is None:
        up = detect_up_axis(model) or "+Z"
    rotated = up != "+Z"
    if rotated:
        from scipy.spatial.transform import Rotation

        turn = _upright_rotation(up)
        turn_q = Rotation.from_matrix(turn).as_quat(scalar_first=True)
        root_spec.pos = turn @ np.asarray(root_spec.pos, float)
        root_spec.quat = quat_multiply(turn_q, np.asarray(root_spec.quat, float))
        gravity = np.asarray(spec.option.gravity, float)
        if np.linalg.norm(gravity) > 0 and np.dot(gravity, _AXIS_VECTORS[up]) < 0:
            spec.option.gravity = [0.0, 0.0, -float(np.linalg.norm(gravity))]
        model = _compile(spec, path)
    floor_added = False
    if floor and not _has_floor(model):
        spec.worldbody.add_geom(name="retarget_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
        floor_added = True
        model = _compile(spec, path)
    fmt = "urdf" if path.suffix.lower() == ".urdf" else "mjcf"
    return model, TargetPrep(
        str(path), fmt, root_spec.name if root_spec is not None else "", free_added, up, detected, rotated, floor_added
    )


def load_model(path: str | Path, up: str | None = None) -> mujoco.MjModel:
    """Compile a target (MJCF or URDF) as `prepare_target` does (free joint, upright);
    raises `ModelError` with MuJoCo's message."""
    return prepare_target(path, up)[0]


def default_target_path() -> Path:
    """The bundled humanoid MJCF (`skeletons/humanoid.xml`), the default retargeting target."""
    return skeleton_path()


def prepare_tree(path: str | Path, up: str | None = None) -> tuple[KinematicTree, TargetPrep]:
    """`prepare_target` as a `KinematicTree` (its `model` the prepared MjModel, with the file's
    path and SHA-256) and what loading did."""
    path = Path(path)
    model, prep = prepare_target(path, up)
    return KinematicTree.from_model(model, str(path.resolve()), hashlib.sha256(path.read_bytes()).hexdigest()), prep


def compile_mjcf(path: str | Path, up: str | None = None) -> KinematicTree:
    """Compile a target at `path` (see `prepare_target`) into its `KinematicTree`."""
    return prepare_tree(path, up)[0]


def forward_kinematics(tree: KinematicTree, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World body positions (F, B, 3) [m] and orientations (F, B, 4) (w, x, y, z) for qpos (F, nq).

    MuJoCo's `mj_kinematics` on the tree's compiled model, one frame after the other.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    if qpos.shape[-1] != tree.nq:
        raise ModelError(f"qpos has {qpos.shape[-1]} entries per frame, the model has nq={tree.nq}")
    model = tree.compiled_model()
    data = mujoco.MjData(model)
    frames = qpos.shape[0]
    xpos = np.empty((frames, model.nbody, 3))
    xquat = np.empty((frames, model.nbody, 4))
    for f in range(frames):
        data.qpos[:] = qpos[f]
        mujoco.mj_kinematics(model, data)
        xpos[f] = data.xpos
        xquat[f] = data.xquat
    return xpos, xquat


def scalar_joint_columns(tree: KinematicTree) -> tuple[np.ndarray, np.ndarray]:
    """qpos addresses of hinge/slide joints and their joint indices."""
    joints = np.flatnonzero(np.isin(tree.jnt_type, (HINGE, SLIDE)))
    return tree.jnt_qposadr[joints], joints


def joint_limit_excess(model, qpos: np.ndarray) -> np.ndarray:
    """(F, J) how far each limited joint is past its range [rad or m], 0 inside it.

    model: a `KinematicTree` or a `mujoco.MjModel` (both carry jnt_type, jnt_limited,
    jnt_range and jnt_qposadr). Hinges and slides compare their value; a ball joint, which
    MuJoCo limits by its rotation angle, compares that angle with range[1].
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    excess = np.zeros((qpos.shape[0], len(model.jnt_type)))
    for j, jtype in enumerate(np.asarray(model.jnt_type, dtype=int)):
        if not model.jnt_limited[j]:
            continue
        adr = int(model.jnt_qposadr[j])
        lo, hi = model.jnt_range[j]
        if jtype in (HINGE, SLIDE):
            excess[:, j] = np.maximum(lo - qpos[:, adr], qpos[:, adr] - hi)
        elif jtype == BALL:
            excess[:, j] = quat_angle(qpos[:, adr : adr + 4]) - hi
    return np.maximum(excess, 0.0)
