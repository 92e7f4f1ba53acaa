"""Robot motion as CSV in the layout of the LAFAN1 humanoid retargeting release.

One row per frame, no header, comma separated:
    root x, y, z [m] (world, Z up), root quaternion x, y, z, w (world, scalar LAST),
    then every hinge (and slide) joint's value [rad or m] in the model's qpos order.
The row describes the model's own qpos: positions are those of the free joint's body.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write_text
from ..errors import RetargetError
from ..mjcf import BALL, FREE, HINGE, SLIDE, KinematicTree


def robot_columns(tree: KinematicTree) -> tuple[int, list[int]]:
    """(qpos address of the free joint, qpos addresses of the scalar joints in qpos order)."""
    free = tree.root_free_joint()
    if free is None:
        raise RetargetError("the robot CSV layout needs a floating base (a free joint); the model has none")
    balls = [tree.joint_names[j] for j in range(len(tree.jnt_type)) if tree.jnt_type[j] == BALL]
    if balls:
        raise RetargetError(f"the robot CSV layout holds hinges only; the model has ball joints: {', '.join(balls)}")
    extra = [tree.joint_names[j] for j in range(len(tree.jnt_type)) if tree.jnt_type[j] == FREE and j != free]
    if extra:
        raise RetargetError(
            f"the robot CSV layout holds one floating base; the model has more free joints: {', '.join(extra)}"
        )
    scalars = [int(tree.jnt_qposadr[j]) for j in range(len(tree.jnt_type)) if tree.jnt_type[j] in (HINGE, SLIDE)]
    return int(tree.jnt_qposadr[free]), sorted(scalars)


def robot_rows(tree: KinematicTree, qpos: np.ndarray) -> np.ndarray:
    """(F, 7 + H) rows: root xyz, root quaternion xyzw, the H scalar joints in qpos order."""
    root, scalars = robot_columns(tree)
    qpos = np.asarray(qpos, float)
    quat = qpos[:, root + 3 : root + 7]
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return np.concatenate([qpos[:, root : root + 3], quat[:, [1, 2, 3, 0]], qpos[:, scalars]], axis=1)


def save_robot_csv(path: str | Path, tree: KinematicTree, qpos: np.ndarray) -> None:
    """Write the rows of `robot_rows` to `path` atomically (9 significant digits)."""
    rows = robot_rows(tree, qpos)
    text = "\n".join(",".join(f"{v:.9g}" for v in row) for row in rows) + "\n"
    atomic_write_text(path, text)


def load_robot_csv(path: str | Path) -> np.ndarray:
    """The rows of a robot CSV as an (F, 7 + H) array."""
    return np.atleast_2d(np.loadtxt(path, delimiter=",", ndmin=2))
