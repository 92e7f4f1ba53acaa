"""Re-rooting (paper section 13): which joints move what when a given body is held fixed.

MuJoCo's tree is rooted at the world (and a free joint on the pelvis). To solve "from a planted
foot" we keep MuJoCo's tree and flip the meaning of the joints between the base body and the
root instead of rebuilding the hierarchy: rotating such a *path joint* by +theta with the base
held fixed moves everything outside the joint body's subtree by -theta about the joint's world
axis through its anchor. The free joint is recomputed afterwards so that the base keeps its
pose (see `kernel.place_base`). Joints off the path move their child side as usual, so effectors
inside the base's subtree are moved only by joints between them and the base.

For each base this module tabulates, per joint, its side (+1 child side moves, -1 root side
moves), its depth (joints between it and the base) and the effectors and joints it moves.
"""

from __future__ import annotations

import numpy as np

from ..mjcf import FREE, KinematicTree


def body_joints(tree: KinematicTree, body: int) -> list[int]:
    start = int(tree.body_jntadr[body])
    return (
        [j for j in range(start, start + int(tree.body_jntnum[body])) if tree.jnt_type[j] != FREE] if start >= 0 else []
    )


def dof_path(tree: KinematicTree, base: int, body: int) -> list[tuple[int, int]]:
    """Joints (joint index, side) met walking from `base` to `body`, nearest to the base first.

    Up from the base to the common ancestor the joints are path joints (side -1), met last joint
    of each body first (the base side of a body is its last joint); down to `body` they are
    ordinary joints (side +1), first joint of each body first.
    """
    up = tree.chain_to_world(base)
    down = tree.chain_to_world(body)
    down_set = set(down)
    lca = next(b for b in up if b in down_set)
    path: list[tuple[int, int]] = []
    for b in up[: up.index(lca)]:
        path.extend((j, -1) for j in reversed(body_joints(tree, b)))
    for b in reversed(down[: down.index(lca)]):
        path.extend((j, +1) for j in body_joints(tree, b))
    return path


def base_tables(
    tree: KinematicTree, base: int, eff_bodies: np.ndarray, link_limits: np.ndarray, free_subtree: np.ndarray
) -> dict[str, np.ndarray]:
    """Tables for one base body.

    eff_bodies: (E,) body of each effector; link_limits: (E,) max joints per effector (0 = all).
    free_subtree: (B,) bodies that move with the root free joint (all True for a fixed base).
    Returns side (J,), depth (J,), moves (J, E) physical motion, influence (J, E) motion allowed
    by the link limits, moved_joints (J, J) [j, k]: joint j's update moves joint k's axis/anchor.
    """
    nj = len(tree.jnt_type)
    ne = len(eff_bodies)
    in_sub = tree.subtree_mask()
    base_anc = set(tree.chain_to_world(base))
    side = np.ones(nj, dtype=np.int64)
    for j in range(nj):
        if int(tree.jnt_body[j]) in base_anc:
            side[j] = -1
    depth = np.zeros(nj, dtype=np.int64)
    for b in range(tree.num_bodies):
        for k, (j, _) in enumerate(dof_path(tree, base, b)):
            depth[j] = max(depth[j], k + 1)
    moves = np.zeros((nj, ne), dtype=bool)
    influence = np.zeros((nj, ne), dtype=bool)
    for e in range(ne):
        chain = dof_path(tree, base, int(eff_bodies[e]))
        if not free_subtree[int(eff_bodies[e])]:
            chain = [(j, s) for j, s in chain if s > 0]
        limit = int(link_limits[e]) or len(chain)
        for rank, (j, _) in enumerate(reversed(chain)):
            moves[j, e] = True
            influence[j, e] = rank < limit
    moved_joints = np.zeros((nj, nj), dtype=bool)
    for j in range(nj):
        if tree.jnt_type[j] == FREE:
            continue
        bj = int(tree.jnt_body[j])
        for k in range(nj):
            if tree.jnt_type[k] == FREE or k == j:
                continue
            bk = int(tree.jnt_body[k])
            if side[j] > 0:
                moved = (in_sub[bk, bj] and bk != bj) or (bk == bj and k > j)
            else:
                moved = (not in_sub[bk, bj] and bool(free_subtree[bk])) or (bk == bj and k < j)
            moved_joints[j, k] = moved
    return {"side": side, "depth": depth, "moves": moves, "influence": influence, "moved_joints": moved_joints}
