"""`retarget inspect MODEL`: what a target model is and how the tool will use it."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from ..jointmap import load_target_map
from ..mjcf import FREE, JOINT_TYPE_NAMES, prepare_tree


def describe_target(path: str | Path, up: str | None = None, map_path: str | Path | None = None) -> dict:
    """JSON-ready description of a target: degrees of freedom, height, mass, feet, the role table
    with the evidence of each role, the effector points, and what loading did to the model."""
    tree, prep = prepare_tree(path, up)
    model = tree.compiled_model()
    target = load_target_map(tree, map_path, model)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    moving = model.geom_bodyid != 0
    low = high = 0.0
    if np.any(moving):
        tops = data.geom_xpos[moving, 2] + model.geom_rbound[moving]
        bottoms = data.geom_xpos[moving, 2] - model.geom_rbound[moving]
        low, high = float(bottoms.min()), float(tops.max())
    from ..roles.target import infer_target_roles

    try:
        inferred = infer_target_roles(model)
        height = inferred.height_m
        forward = [round(v, 3) for v in inferred.forward]
    except Exception:  # a model the structure cannot read still gets described by names
        height, forward = high - low, None
    counts: dict[str, int] = {}
    for jtype in model.jnt_type:
        counts[JOINT_TYPE_NAMES[int(jtype)]] = counts.get(JOINT_TYPE_NAMES[int(jtype)], 0) + 1
    roles = [
        {
            "role": role,
            "body": body,
            "joints": list(target.joints.get(role, ())),
            "evidence": target.evidence.get(role, ""),
        }
        for role, body in target.roles.items()
    ]
    points = {
        name: {"body": body, "point_m": [round(float(v), 4) for v in point], "evidence": target.evidence.get(name, "")}
        for name, (body, point) in target.points.items()
    }
    return {
        "model": str(path),
        "format": prep.file_format,
        "bodies": int(model.nbody - 1),
        "joints": counts,
        "dof": int(model.nv - (6 if np.any(model.jnt_type == FREE) else 0)),
        "nq": int(model.nq),
        "nv": int(model.nv),
        "actuators": int(model.nu),
        "height_m": round(float(height), 4),
        "mass_kg": round(float(model.body_mass.sum()), 3),
        "feet": [target.roles["left_ankle"], target.roles["right_ankle"]],
        "forward": forward,
        "loading": prep.describe(),
        "target_map": target.path or "(inferred from the model)",
        "roles": roles,
        "effectors": points,
    }


def format_target(info: dict) -> str:
    """The description as text, one screen."""
    joints = ", ".join(f"{n} {k}" for k, n in info["joints"].items())
    load = info["loading"]
    notes = []
    if load["free_joint_added"]:
        notes.append(f"free joint added on {load['root_body']!r}")
    if load["rotated_upright"]:
        notes.append(f"up axis {load['up_axis']} ({'detected' if load['up_detected'] else 'given'}), turned upright")
    lines = [
        f"model      {info['model']} ({info['format']})",
        f"dof        {info['dof']} (+6 floating base; {joints}; nq {info['nq']}, {info['actuators']} actuators)",
        f"height     {info['height_m']:.3f} m (rest pose, lowest to highest geom)",
        f"mass       {info['mass_kg']:.2f} kg",
        f"feet       {info['feet'][0]} (left), {info['feet'][1]} (right)",
        f"loading    {'; '.join(notes) if notes else 'as written (free joint, Z up)'}",
        f"role map   {info['target_map']}",
        "roles",
    ]
    width = max((len(r["role"]) for r in info["roles"]), default=4)
    body_width = max((len(r["body"]) for r in info["roles"]), default=4)
    for row in info["roles"]:
        joints_text = f" [{', '.join(row['joints'])}]" if row["joints"] else ""
        lines.append(f"  {row['role']:<{width}}  {row['body']:<{body_width}}  {row['evidence']}{joints_text}")
    lines.append("effectors")
    for name, point in info["effectors"].items():
        x, y, z = point["point_m"]
        lines.append(f"  {name:<{width}}  {point['body']} + ({x:.3f}, {y:.3f}, {z:.3f}) m  {point['evidence']}")
    return "\n".join(lines)
