"""A target model made ready for validation: model copies, feet, support points, limits.

Three copies of the model serve the three passes: `model_kin` makes every body geom collidable
with every other (self-penetration) and nothing collide with the world, `model_inv` disables
constraints so that `mj_inverse` leaves the contact forces to the support fit, and `model` itself
(untouched) is what the rollout steps.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ModelError
from ..mjcf import subtree_bodies
from .feet import find_feet
from .geometry import GeomPoints

_J = mujoco.mjtJoint
DEFAULT_GRAVITY = 9.81


@dataclass(frozen=True, eq=False)
class PreparedModel:
    """Everything about a model that the checks need, computed once.

    root_joint / root_body / root_dof: the free joint of the floating base, or -1 when fixed.
    feet: body ids (left, right); point_side: (P,) 0 left foot, 1 right foot, -1 other geoms.
    self_pair_allowed: (G, G) bool, geom pairs whose overlap counts as self-penetration.
    mass_kg, gravity_m_s2, com_height_m: body weight scale m g and lever h (rest-pose centre of
    mass above the lowest support point) of the residual fractions.
    rot_dof: (nv,) bool, rotational degrees of freedom (hinge, ball, free angular).
    torque_lo / torque_hi: (nv,) joint-space actuator limits [N m or N]; actuated: (nv,) bool;
    limited: (nv,) bool, actuated with a finite limit.
    """

    model: mujoco.MjModel
    model_kin: mujoco.MjModel
    model_inv: mujoco.MjModel
    root_joint: int
    root_body: int
    root_dof: int
    head_body: int
    feet: tuple[int, int]
    points: GeomPoints
    point_side: np.ndarray
    self_pair_allowed: np.ndarray
    mass_kg: float
    gravity_m_s2: float
    com_height_m: float
    rot_dof: np.ndarray
    dof_names: tuple[str, ...]
    body_names: tuple[str, ...]
    torque_lo: np.ndarray
    torque_hi: np.ndarray
    actuated: np.ndarray
    limited: np.ndarray

    @property
    def has_free_root(self) -> bool:
        return self.root_joint >= 0


def _name(model: mujoco.MjModel, obj, i: int, prefix: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{prefix}{i}"


def prepare(
    model: mujoco.MjModel, feet: tuple[int, int] | None = None, roles: dict[str, str] | None = None
) -> PreparedModel:
    """Analyse `model` once; `feet` (body ids) or `roles` override the foot search."""
    if model.nbody < 2:
        raise ModelError("the model has no moving body")
    body_names = tuple(_name(model, mujoco.mjtObj.mjOBJ_BODY, i, "body") for i in range(model.nbody))
    dof_names = []
    for j in range(model.njnt):
        jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
        n = {_J.mjJNT_FREE: 6, _J.mjJNT_BALL: 3}.get(int(model.jnt_type[j]), 1)
        dof_names += [jname] if n == 1 else [f"{jname}[{k}]" for k in range(n)]

    free = np.flatnonzero(model.jnt_type == _J.mjJNT_FREE)
    root_joint = int(free[0]) if free.size else -1
    root_body = int(model.jnt_bodyid[root_joint]) if root_joint >= 0 else 1
    root_dof = int(model.jnt_dofadr[root_joint]) if root_joint >= 0 else -1

    left, right = feet if feet is not None else find_feet(model, roles)
    points = GeomPoints.from_model(model)
    body_side = np.full(model.nbody, -1)
    body_side[subtree_bodies(model.body_parentid, left)] = 0
    body_side[subtree_bodies(model.body_parentid, right)] = 1
    point_side = body_side[model.geom_bodyid[points.point_geom]] if points.point_geom.size else np.zeros(0, int)
    if not np.any(point_side == 0) or not np.any(point_side == 1):
        raise ModelError(f"the feet {body_names[left]!r} / {body_names[right]!r} carry no geoms to stand on")

    model_kin = _collide_all_bodies(model)
    model_inv = copy.copy(model)
    model_inv.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)

    rest = mujoco.MjData(model)
    mujoco.mj_kinematics(model, rest)
    mujoco.mj_comPos(model, rest)
    lowest = points.world_points(model, rest.geom_xpos[None], rest.geom_xmat.reshape(1, -1, 3, 3))[0, :, 2].min()
    com_height = float(rest.subtree_com[0, 2] - lowest)
    gravity = float(np.linalg.norm(model.opt.gravity)) or DEFAULT_GRAVITY

    lo, hi, actuated = actuator_limits(model)
    return PreparedModel(
        model=model,
        model_kin=model_kin,
        model_inv=model_inv,
        root_joint=root_joint,
        root_body=root_body,
        root_dof=root_dof,
        head_body=_head_body(model, body_names, rest),
        feet=(int(left), int(right)),
        points=points,
        point_side=np.asarray(point_side, int),
        self_pair_allowed=_self_pairs(model, model_kin),
        mass_kg=float(model.body_mass.sum()),
        gravity_m_s2=gravity,
        com_height_m=com_height if com_height > 0.05 else 1.0,
        rot_dof=_rotational_dofs(model),
        dof_names=tuple(dof_names),
        body_names=body_names,
        torque_lo=lo,
        torque_hi=hi,
        actuated=actuated,
        limited=actuated & np.isfinite(lo) & np.isfinite(hi),
    )


def _head_body(model: mujoco.MjModel, names: tuple[str, ...], rest: mujoco.MjData) -> int:
    heads = [b for b in range(1, model.nbody) if "head" in names[b].lower()]
    if heads:
        return min(heads)
    return int(np.argmax(rest.xpos[1:, 2]) + 1)  # the highest body of the rest pose


def _rotational_dofs(model: mujoco.MjModel) -> np.ndarray:
    rot = np.zeros(model.nv, bool)
    for j in range(model.njnt):
        adr, jtype = int(model.jnt_dofadr[j]), int(model.jnt_type[j])
        if jtype == _J.mjJNT_HINGE:
            rot[adr] = True
        elif jtype == _J.mjJNT_BALL:
            rot[adr : adr + 3] = True
        elif jtype == _J.mjJNT_FREE:
            rot[adr + 3 : adr + 6] = True
    return rot


def _collide_all_bodies(model: mujoco.MjModel) -> mujoco.MjModel:
    kin = copy.copy(model)
    moving = kin.geom_bodyid != 0
    kin.geom_contype[:] = np.where(moving, 1, 0)
    kin.geom_conaffinity[:] = np.where(moving, 1, 0)
    kin.geom_margin[:] = 0.0
    kin.geom_gap[:] = 0.0
    kin.body_contype[:] = 0
    kin.body_conaffinity[:] = 0
    bodies = np.unique(kin.geom_bodyid[moving])
    kin.body_contype[bodies] = 1
    kin.body_conaffinity[bodies] = 1
    return kin


def _self_pairs(model: mujoco.MjModel, model_kin: mujoco.MjModel) -> np.ndarray:
    """Geom pairs whose contact counts: moving, not the same or parent/child bodies, and not
    already overlapping in the rest pose (designed overlaps, e.g. a thigh capsule in the hip)."""
    body = model.geom_bodyid
    parent = model.body_parentid
    b1, b2 = body[:, None], body[None, :]
    allowed = (b1 != 0) & (b2 != 0) & (b1 != b2) & (parent[b1] != b2) & (parent[b2] != b1)
    rest = mujoco.MjData(model_kin)
    mujoco.mj_kinematics(model_kin, rest)
    mujoco.mj_collision(model_kin, rest)
    for i in range(rest.ncon):
        g1, g2 = rest.contact.geom[i]
        allowed[g1, g2] = allowed[g2, g1] = False
    return allowed


def actuator_limits(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint-space torque limits (lo, hi) (nv,) and which dofs an actuator drives.

    forcerange when force-limited, else for a motor (fixed gain, no bias) the gear-scaled
    ctrlrange; an actuator without either contributes an unbounded range. The sum on a joint is
    then clamped to the joint's own actuatorfrcrange when it declares one: MuJoCo clamps the
    total actuator force on that joint there (robots such as Unitree G1 give their motors'
    torque limits only this way, on position servos that have no forcerange).
    """
    lo = np.zeros(model.nv)
    hi = np.zeros(model.nv)
    actuated = np.zeros(model.nv, bool)
    joint_trn = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) not in joint_trn:
            continue
        j = int(model.actuator_trnid[a, 0])
        if int(model.jnt_type[j]) not in (_J.mjJNT_HINGE, _J.mjJNT_SLIDE):
            continue
        dof = int(model.jnt_dofadr[j])
        gear = float(model.actuator_gear[a, 0])
        if model.actuator_forcelimited[a]:
            force = np.array(model.actuator_forcerange[a], float)
        elif (
            int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
            and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
            and model.actuator_ctrllimited[a]
        ):
            force = model.actuator_gainprm[a, 0] * np.array(model.actuator_ctrlrange[a], float)
        else:
            force = np.array([-np.inf, np.inf])
        torque = np.sort(gear * force)
        torque = np.nan_to_num(torque, nan=0.0, posinf=np.inf, neginf=-np.inf)
        lo[dof] += torque[0]
        hi[dof] += torque[1]
        actuated[dof] = True
    for capped in np.flatnonzero(model.jnt_actfrclimited):
        if int(model.jnt_type[capped]) in (_J.mjJNT_HINGE, _J.mjJNT_SLIDE):
            dof = int(model.jnt_dofadr[capped])
            lo[dof] = max(lo[dof], float(model.jnt_actfrcrange[capped, 0]))
            hi[dof] = min(hi[dof], float(model.jnt_actfrcrange[capped, 1]))
    lo[~actuated] = 0.0
    hi[~actuated] = 0.0
    return lo, hi, actuated
