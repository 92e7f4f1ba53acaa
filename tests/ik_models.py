"""Inline MJCF models for the IK tests (the paper's chains and trees, ball joints, humanoid)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from retarget.conventions import quat_to_matrix
from retarget.ik import Effector
from retarget.mjcf import HINGE, KinematicTree, forward_kinematics

REPO = Path(__file__).resolve().parents[1]
HUMANOID = REPO / "skeletons" / "humanoid.xml"


def tree_from_xml(xml: str) -> KinematicTree:
    return KinematicTree.from_model(mujoco.MjModel.from_xml_string(xml))


def _wrap(body: str, free: bool = False) -> str:
    root = '<freejoint name="root"/>' if free else ""
    return f"""<mujoco><worldbody><body name="base" pos="0 0 0">{root}
    <geom type="sphere" size="0.01"/>{body}</body></worldbody></mujoco>"""


def chain_xml(
    n: int, length: float = 1.0, axes: str = "z", range_deg: float = 170.0, joint: str = "hinge", prefix: str = "l"
) -> str:
    """n links along +x, each with one joint at its start; axes cycles through e.g. "zy"."""
    link = length / n
    xml = ""
    for i in range(n):
        axis = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}[axes[i % len(axes)]]
        pos = "0 0 0" if i == 0 else f"{link} 0 0"
        if joint == "ball":
            j = f'<joint name="{prefix}j{i}" type="ball" range="0 {range_deg}"/>'
        else:
            j = f'<joint name="{prefix}j{i}" type="hinge" axis="{axis}" range="{-range_deg} {range_deg}"/>'
        xml += f'<body name="{prefix}{i}" pos="{pos}">{j}<geom type="capsule" fromto="0 0 0 {link} 0 0" size="0.01"/>'
    xml += "</body>" * n
    return xml


def chain_tree(n: int, **kw) -> KinematicTree:
    return tree_from_xml(_wrap(chain_xml(n, **kw)))


def chain_tip(n: int, length: float = 1.0, prefix: str = "l", name: str = "tip", **kw) -> Effector:
    return Effector(name, f"{prefix}{n - 1}", (length / n, 0.0, 0.0), **kw)


def branching_tree(trunk: int, branches: int, branch_len: int) -> tuple[KinematicTree, list[Effector]]:
    """A trunk of `trunk` links splitting into `branches` chains (3D: axes alternate y/z)."""
    xml = chain_xml(trunk, length=0.3 * trunk, axes="yz", prefix="t")
    inner = ""
    for b in range(branches):
        ang = 2 * np.pi * b / branches
        sub = chain_xml(branch_len, length=0.2 * branch_len, axes="zy", prefix=f"b{b}_")
        sub = sub.replace(
            f'<body name="b{b}_0" pos="0 0 0">',
            f'<body name="b{b}_0" pos="0.3 0 0" euler="{np.degrees(ang):.3f} 0 {30 * (b % 3) - 30}">',
            1,
        )
        inner += sub
    close = "</body>" * trunk
    xml = xml[: len(xml) - len(close)] + inner + close
    tree = tree_from_xml(_wrap(xml))
    effs = [Effector(f"tip{b}", f"b{b}_{branch_len - 1}", (0.2, 0.0, 0.0)) for b in range(branches)]
    return tree, effs


def random_qpos(tree: KinematicTree, rng: np.random.Generator, frac: float = 0.8, n: int = 1) -> np.ndarray:
    """(n, nq) random configurations inside `frac` of every hinge range (others at qpos0)."""
    q = np.tile(tree.qpos0, (n, 1))
    for j, t in enumerate(tree.jnt_type):
        if t == HINGE:
            lo, hi = tree.jnt_range[j] if tree.jnt_limited[j] else (-np.pi, np.pi)
            mid, half = (lo + hi) / 2, (hi - lo) / 2
            q[:, tree.jnt_qposadr[j]] = rng.uniform(mid - frac * half, mid + frac * half, n)
    return q


def effector_positions(tree: KinematicTree, effectors, qpos: np.ndarray) -> np.ndarray:
    """(F, E, 3) world positions of the effector points for qpos (F, nq)."""
    xpos, xquat = forward_kinematics(tree, qpos)
    out = []
    for e in effectors:
        b = tree.body(e.body)
        out.append(xpos[:, b] + np.einsum("fij,j->fi", quat_to_matrix(xquat[:, b]), np.asarray(e.point)))
    return np.stack(out, axis=1)


def humanoid_effectors(tree: KinematicTree) -> list[Effector]:
    model = mujoco.MjModel.from_xml_path(str(HUMANOID))
    out = []
    for site in ("left_toe", "right_toe", "left_hand_site", "right_hand_site", "head_site"):
        sid = model.site(site).id
        out.append(Effector(site, tree.body_names[model.site_bodyid[sid]], model.site_pos[sid]))
    return out


def hinge_values(tree: KinematicTree, qpos: np.ndarray) -> np.ndarray:
    """(F, H) hinge angles and their (H, 2) ranges."""
    hinges = np.flatnonzero(tree.jnt_type == HINGE)
    return qpos[:, tree.jnt_qposadr[hinges]], tree.jnt_range[hinges]
