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

from .errors import ModelError, UnknownNameError
from .resources import skeleton_path

FREE, BALL, SLIDE, HINGE = (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL),
                            int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))
JOINT_TYPE_NAMES = {FREE: "free", BALL: "ball", SLIDE: "slide", HINGE: "hinge"}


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

    def root_free_joint(self) -> int | None:
        """Index of the free joint of the first moving body, or None for a fixed-base model."""
        free = np.flatnonzero(self.jnt_type == FREE)
        return int(free[0]) if free.size else None

    @classmethod
    def from_model(cls, model: mujoco.MjModel, model_path: str = "", model_sha256: str = "") -> "KinematicTree":
        prefixes = {mujoco.mjtObj.mjOBJ_BODY: "body", mujoco.mjtObj.mjOBJ_JOINT: "joint",
                    mujoco.mjtObj.mjOBJ_SITE: "site"}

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


def load_model(path: str | Path) -> mujoco.MjModel:
    """Compile an MJCF file with MuJoCo; raises `ModelError` with MuJoCo's message."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such MJCF file")
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # mujoco raises ValueError with the compiler's message
        # The compiler's message spans lines ("XML Error: ...\nElement 'joint', line 3"): the
        # CLI prints errors as one line.
        reason = ""
        for line in filter(None, (raw.strip() for raw in str(exc).splitlines())):
            reason += ("" if not reason else " " if reason.endswith(":") else "; ") + line
        raise ModelError(f"{path}: MuJoCo could not compile it: {reason}") from None


def default_target_path() -> Path:
    """The bundled humanoid MJCF (`skeletons/humanoid.xml`), the default retargeting target."""
    return skeleton_path()


def compile_mjcf(path: str | Path) -> KinematicTree:
    """Compile MJCF at `path` into its `KinematicTree`."""
    path = Path(path)
    model = load_model(path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return KinematicTree.from_model(model, str(path.resolve()), digest)


def forward_kinematics(tree: KinematicTree, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World body positions (F, B, 3) [m] and orientations (F, B, 4) (w, x, y, z) for qpos (F, nq).

    MuJoCo's `mj_kinematics` on the tree's compiled model, one frame after the other.
    """
    qpos = np.atleast_2d(np.asarray(qpos, dtype=float))
    if qpos.shape[-1] != tree.nq:
        raise ModelError(f"qpos has {qpos.shape[-1]} entries per frame, the model has nq={tree.nq}")
    if tree.model is None:
        raise ModelError("this kinematic tree has no compiled MuJoCo model (build it with KinematicTree.from_model)")
    model = tree.model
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
            quat = qpos[:, adr:adr + 4]
            w = np.abs(quat[:, 0]) / np.maximum(np.linalg.norm(quat, axis=1), 1e-12)
            excess[:, j] = 2.0 * np.arccos(np.clip(w, 0.0, 1.0)) - hi
    return np.maximum(excess, 0.0)
