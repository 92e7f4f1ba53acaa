"""A source skeleton as its own MuJoCo target (used by `retarget cleanup`).

Every rotating joint becomes a body with a ball joint (the root gets a free joint), End Sites
become joint-less bodies, and each bone gets a thin capsule so the model has mass. A `Motion`
maps onto such a model's qpos exactly: free joint = root translation + rotation, each ball
joint = the local rotation quaternion (w, x, y, z).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from .errors import ValidationError
from .mjcf import KinematicTree
from .skeleton import Motion, Skeleton

BONE_RADIUS_M = 0.02


def _body_name(name: str) -> str:
    # MuJoCo names may hold any character but must be unique; keep the source's names as they are.
    return name


def skeleton_to_mjcf(skeleton: Skeleton, offsets: np.ndarray | None = None, model_name: str = "source") -> str:
    """MJCF text of `skeleton`: free root, ball joints, End Sites as fixed bodies.

    offsets: (J, 3) bone offsets [m] to use instead of `skeleton.offsets` (e.g. a clip's median
    per-frame offsets when its joints carry position channels).
    """
    offsets = skeleton.offsets if offsets is None else np.asarray(offsets, float)
    root = ET.Element("mujoco", model=model_name)
    ET.SubElement(root, "compiler", angle="radian")
    ET.SubElement(root, "option", timestep="0.002")
    worldbody = ET.SubElement(root, "worldbody")
    ET.SubElement(worldbody, "geom", name="floor", type="plane", size="20 20 0.1", contype="1", conaffinity="1")
    elements: list[ET.Element] = []
    for j, name in enumerate(skeleton.names):
        parent = skeleton.parents[j]
        container = worldbody if parent < 0 else elements[parent]
        pos = " ".join(f"{v:.12g}" for v in (offsets[j] if parent >= 0 else np.zeros(3)))
        body = ET.SubElement(container, "body", name=_body_name(name), pos=pos)
        elements.append(body)
        if parent < 0:
            ET.SubElement(body, "freejoint", name=f"{name}_root")
        elif not skeleton.end_site[j]:
            ET.SubElement(body, "joint", name=f"{name}_ball", type="ball", limited="false", damping="1")
        if parent >= 0:
            length = float(np.linalg.norm(offsets[j]))
            parent_body = elements[parent]
            if length > 1e-6:
                tail = " ".join(f"{v:.12g}" for v in offsets[j])
                ET.SubElement(parent_body, "geom", type="capsule", size=f"{BONE_RADIUS_M}",
                              fromto=f"0 0 0 {tail}", density="500", contype="0", conaffinity="0")
    for j, body in enumerate(elements):
        if not any(child.tag == "geom" for child in body):
            ET.SubElement(body, "geom", type="sphere", size=f"{BONE_RADIUS_M}", density="500",
                          contype="0", conaffinity="0")
    return ET.tostring(root, encoding="unicode")


def skeleton_tree(skeleton: Skeleton, offsets: np.ndarray | None = None) -> tuple[mujoco.MjModel, KinematicTree]:
    """Compile `skeleton_to_mjcf` and return the model and its kinematic tree."""
    xml = skeleton_to_mjcf(skeleton, offsets)
    model = mujoco.MjModel.from_xml_string(xml)
    return model, KinematicTree.from_model(model, model_path="", model_sha256="")


def motion_to_qpos(motion: Motion, tree: KinematicTree) -> np.ndarray:
    """(F, nq) qpos of the self model reproducing `motion` (fixed offsets assumed)."""
    skel = motion.skeleton
    qpos = np.tile(tree.qpos0, (motion.num_frames, 1))
    for j, name in enumerate(skel.names):
        if skel.end_site[j]:
            continue
        body = tree.body(_body_name(name))
        joint = tree.body_jntadr[body]
        adr = tree.jnt_qposadr[joint]
        if skel.parents[j] < 0:
            qpos[:, adr:adr + 3] = motion.root_translation
            qpos[:, adr + 3:adr + 7] = motion.local_rotations[:, j]
        else:
            qpos[:, adr:adr + 4] = motion.local_rotations[:, j]
    return qpos


def qpos_to_motion(qpos: np.ndarray, tree: KinematicTree, template: Motion) -> Motion:
    """Inverse of `motion_to_qpos`: a Motion on `template.skeleton` from self-model qpos (F, nq)."""
    qpos = np.asarray(qpos, float)
    if qpos.ndim != 2 or qpos.shape[1] != tree.nq:
        raise ValidationError("qpos", f"shape (F, {tree.nq})", f"shape {qpos.shape}")
    skel = template.skeleton
    rotations = np.tile([1.0, 0.0, 0.0, 0.0], (qpos.shape[0], skel.num_joints, 1))
    root = np.zeros((qpos.shape[0], 3))
    for j, name in enumerate(skel.names):
        if skel.end_site[j]:
            continue
        body = tree.body(_body_name(name))
        adr = tree.jnt_qposadr[tree.body_jntadr[body]]
        if skel.parents[j] < 0:
            root = qpos[:, adr:adr + 3]
            quat = qpos[:, adr + 3:adr + 7]
        else:
            quat = qpos[:, adr:adr + 4]
        rotations[:, j] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return Motion(skeleton=skel, fps=template.fps, root_translation=root, local_rotations=rotations)
