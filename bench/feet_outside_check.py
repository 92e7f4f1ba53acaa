"""An outside check of the run summary's foot figures, written apart from retarget.validation.

    .venv/bin/python bench/feet_outside_check.py RESULT.npz MODEL.xml

Per foot collision geom and frame, the lowest material point from the geom's own shape (box
corners, mesh vertices, the bottom of a sphere, capsule or cylinder end), with MuJoCo's
mj_kinematics only (no mj_geomDistance); touching within 5 mm of z = 0; skid = horizontal
displacement of that geom-fixed point to the next frame. Averaged per geom-frame (the summary
takes the worse geom of each foot-frame, so its mean is at least this one). The model is loaded
as `retarget run` loaded it (`retarget.mjcf.prepare_target`), since qpos is in its coordinates.
"""

import json
import sys

import mujoco
import numpy as np

from retarget.mjcf import prepare_target

npz, model_path = sys.argv[1], sys.argv[2]
r = np.load(npz, allow_pickle=False)
info = json.loads(str(r["info_json"]))
model, _ = prepare_target(model_path)
data = mujoco.MjData(model)
qpos, fps = r["qpos"], float(r["fps"])
feet = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in info["foot_bodies"]]


def subtree(b):
    return {c for c in range(model.nbody) if any(a == b for a in _anc(c))}


def _anc(c):
    while c > 0:
        yield c
        c = model.body_parentid[c]


geoms = {
    k: [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in subtree(b) and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    for k, b in enumerate(feet)
}


def local_points(g):
    t, s = int(model.geom_type[g]), model.geom_size[g]
    if t == int(mujoco.mjtGeom.mjGEOM_BOX):
        return np.array([[x, y, z] for x in (-s[0], s[0]) for y in (-s[1], s[1]) for z in (-s[2], s[2])])
    if t == int(mujoco.mjtGeom.mjGEOM_MESH):
        m = model.geom_dataid[g]
        a = model.mesh_vertadr[m]
        n = model.mesh_vertnum[m]
        return model.mesh_vert[a : a + n].astype(float)
    return None  # sphere/capsule/cylinder/ellipsoid handled by radius below


F = len(qpos)
low = {}
pts = {}
for f in range(F):
    data.qpos[:] = qpos[f]
    mujoco.mj_kinematics(model, data)
    for k, gl in geoms.items():
        for g in gl:
            R = data.geom_xmat[g].reshape(3, 3)
            c = data.geom_xpos[g]
            lp = local_points(g)
            if lp is None:
                t, s = int(model.geom_type[g]), model.geom_size[g]
                half = s[1] if t in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)) else 0.0
                ends = np.array([[0, 0, -half], [0, 0, half]])
                w = c + ends @ R.T
                i = int(np.argmin(w[:, 2]))
                z = w[i, 2] - s[0]
                local = ends[i] + R.T @ np.array([0, 0, -s[0]])
            else:
                w = c + lp @ R.T
                i = int(np.argmin(w[:, 2]))
                z = w[i, 2]
                local = lp[i]
            low.setdefault((k, g), []).append((z, local))
# skid of the lowest point (body-fixed in its geom) to the next frame
speeds = []
touch = 0
total = 0
for (_k, g), seq in low.items():
    for f in range(F - 1):
        z, local = seq[f]
        total += 1
        if z > 0.005:
            continue
        touch += 1
        data.qpos[:] = qpos[f]
        mujoco.mj_kinematics(model, data)
        p0 = data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ local
        data.qpos[:] = qpos[f + 1]
        mujoco.mj_kinematics(model, data)
        p1 = data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ local
        speeds.append(np.linalg.norm((p1 - p0)[:2]) * fps * 100)
speeds = np.array(speeds)
print(f"geoms per foot {[len(v) for v in geoms.values()]}; touching geom-frames {touch}/{total}")
print(
    f"independent: skid mean {speeds.mean():.2f} cm/s, p95 {np.percentile(speeds, 95):.2f}, "
    f"drag>20cm/s {np.mean(speeds > 20) * 100:.2f}%, deepest {-min(z for s in low.values() for z, _ in s) * 1000:.1f} mm"
)
