"""Support points of geoms: the points of each geom that can be its lowest.

For every geom attached to a moving body, a small set of world points per frame among which its
lowest point always is: the bottom of a sphere, the bottoms of a capsule's end caps, the lowest
rim points of a cylinder's end faces, the lowest point of an ellipsoid, a box's corners, a mesh's
convex-hull vertices. Their heights give floor penetration exactly (the floor is z = 0), and the
ones near the floor are where contact forces may act.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial import ConvexHull, QhullError

_T = mujoco.mjtGeom
_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
MAX_MESH_POINTS = 128
_DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True, eq=False)
class GeomPoints:
    """Per-geom recipes; `point_geom`: (P,) geom id of each support point."""

    geoms: np.ndarray
    point_geom: np.ndarray
    _mesh_local: dict

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> GeomPoints:
        geoms, point_geom, mesh_local = [], [], {}
        for g in range(model.ngeom):
            if model.geom_bodyid[g] == 0:
                continue  # static world geoms (the floor) never move
            gtype = int(model.geom_type[g])
            count = {
                _T.mjGEOM_SPHERE: 1,
                _T.mjGEOM_ELLIPSOID: 1,
                _T.mjGEOM_CAPSULE: 2,
                _T.mjGEOM_CYLINDER: 2,
                _T.mjGEOM_BOX: 8,
            }.get(gtype)
            if gtype == _T.mjGEOM_MESH:
                local = _mesh_points(model, g)
                mesh_local[g] = local
                count = len(local)
            if not count:
                continue  # planes, height fields, SDFs on moving bodies: no support points
            geoms.append(g)
            point_geom.extend([g] * count)
        return cls(np.array(geoms, np.int64), np.array(point_geom, np.int64), mesh_local)

    def world_points(self, model: mujoco.MjModel, geom_xpos: np.ndarray, geom_xmat: np.ndarray) -> np.ndarray:
        """(F, P, 3) world support points [m] from geom poses (F, G, 3) and (F, G, 3, 3)."""
        out = []
        for g in self.geoms:
            c = geom_xpos[:, g]
            rot = geom_xmat[:, g]
            size = model.geom_size[g]
            gtype = int(model.geom_type[g])
            axis = rot[:, :, 2]
            if gtype == _T.mjGEOM_SPHERE:
                pts = (c + size[0] * _DOWN)[:, None]
            elif gtype == _T.mjGEOM_CAPSULE:
                ends = c[:, None] + np.array([-1.0, 1.0])[None, :, None] * size[1] * axis[:, None]
                pts = ends + size[0] * _DOWN
            elif gtype == _T.mjGEOM_CYLINDER:
                ends = c[:, None] + np.array([-1.0, 1.0])[None, :, None] * size[1] * axis[:, None]
                # lowest rim direction: down, made perpendicular to the axis
                down = _DOWN - (axis @ _DOWN)[:, None] * axis
                norm = np.linalg.norm(down, axis=1, keepdims=True)
                down = np.where(norm > 1e-9, down / np.maximum(norm, 1e-12), 0.0)
                pts = ends + size[0] * down[:, None]
            elif gtype == _T.mjGEOM_ELLIPSOID:
                a = rot * size[None, None, :]  # columns scaled by the semi-axes
                at_z = a[:, 2, :]  # A^T e_z
                norm = np.maximum(np.linalg.norm(at_z, axis=1, keepdims=True), 1e-12)
                pts = (c - np.einsum("fij,fj->fi", a, at_z) / norm)[:, None]
            elif gtype == _T.mjGEOM_BOX:
                local = _BOX_SIGNS * size
                pts = c[:, None] + np.einsum("fij,pj->fpi", rot, local)
            else:  # mesh
                pts = c[:, None] + np.einsum("fij,pj->fpi", rot, self._mesh_local[g])
            out.append(pts)
        if not out:
            return np.zeros((geom_xpos.shape[0], 0, 3))
        return np.concatenate(out, axis=1)


def _mesh_points(model: mujoco.MjModel, g: int) -> np.ndarray:
    mesh = int(model.geom_dataid[g])
    start, count = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    verts = np.array(model.mesh_vert[start : start + count], float)
    try:
        verts = verts[ConvexHull(verts).vertices]
    except (QhullError, ValueError):
        pass  # flat or tiny meshes: keep every vertex
    if len(verts) > MAX_MESH_POINTS:
        # keep the lowest-reaching directions well covered: an even subset plus the extremes
        keep = set(np.linspace(0, len(verts) - 1, MAX_MESH_POINTS - 6).astype(int))
        keep.update(int(i) for i in np.argmin(verts, axis=0))
        keep.update(int(i) for i in np.argmax(verts, axis=0))
        verts = verts[sorted(keep)]
    return verts
