"""Write tests/data/soma_style_apose.bvh: a small BVH in the style of NVIDIA's SOMA rig.

Built from the published description of SOMA BVH (BONES-SEED): a `Root` joint on the floor above
`Hips`, 6 channels on every joint, MotionBuilder bone axes (each bone along its joint's local X),
an A-pose, fingers and eyes, `LeftLeg` for the thigh and `LeftShin` for the shin, and OFFSET lines
with six numbers: the translation, then the joint's rest rotation in degrees (in the joint's
channel order, ZYX here). Units cm, Y-up, the body faces +Z (its left is +X).

`APOSE` holds the world rest position of every joint [cm]; the file's offsets and rest rotations
are derived from it, so a reader that applies the rest rotations gets `APOSE` back.
Run: python tests/data/make_soma_style.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

# name, parent, world rest position [cm] (Y up, facing +Z, left = +X)
JOINTS = [
    ("Root", None, (0, 0, 0)),
    ("Hips", "Root", (0, 95, 0)),
    ("Spine1", "Hips", (0, 105, 0)),
    ("Spine2", "Spine1", (0, 118, 0)),
    ("Chest", "Spine2", (0, 132, 0)),
    ("Neck1", "Chest", (0, 148, 0)),
    ("Neck2", "Neck1", (0, 154, 1)),
    ("Head", "Neck2", (0, 160, 1)),
    ("HeadEnd", "Head", (0, 180, 1)),
    ("LeftEye", "Head", (3, 167, 9)),
    ("LeftEyeEnd", "LeftEye", (3, 167, 11)),
    ("RightEye", "Head", (-3, 167, 9)),
    ("RightEyeEnd", "RightEye", (-3, 167, 11)),
]
for side, x in (("Left", 1), ("Right", -1)):
    JOINTS += [
        (f"{side}Shoulder", "Chest", (3 * x, 143, 0)),
        (f"{side}Arm", f"{side}Shoulder", (17 * x, 143, -1)),
        # A-pose: the arm hangs 45 degrees below the horizontal
        (f"{side}ForeArm", f"{side}Arm", (37.5 * x, 122.5, -1)),
        (f"{side}Hand", f"{side}ForeArm", (55.2 * x, 104.8, 0)),
        (f"{side}HandThumb1", f"{side}Hand", (57 * x, 102, 3)),
        (f"{side}HandThumb2", f"{side}HandThumb1", (59 * x, 99, 5)),
        (f"{side}HandThumbEnd", f"{side}HandThumb2", (60 * x, 97, 6)),
        (f"{side}HandIndex1", f"{side}Hand", (61 * x, 99, 2)),
        (f"{side}HandIndex2", f"{side}HandIndex1", (64 * x, 96, 2)),
        (f"{side}HandIndexEnd", f"{side}HandIndex2", (66 * x, 94, 2)),
        (f"{side}HandMiddle1", f"{side}Hand", (61.5 * x, 98.5, 0)),
        (f"{side}HandMiddle2", f"{side}HandMiddle1", (64.5 * x, 95.5, 0)),
        (f"{side}HandMiddleEnd", f"{side}HandMiddle2", (67 * x, 93, 0)),
        (f"{side}Leg", "Hips", (9 * x, 91, 0)),
        (f"{side}Shin", f"{side}Leg", (10 * x, 50, 1)),
        (f"{side}Foot", f"{side}Shin", (10 * x, 9, -2)),
        (f"{side}ToeBase", f"{side}Foot", (11 * x, 2, 12)),
        (f"{side}ToeEnd", f"{side}ToeBase", (11 * x, 2, 19)),
    ]
NAMES = [name for name, _, _ in JOINTS]
PARENT = {name: parent for name, parent, _ in JOINTS}
APOSE = {name: np.array(pos, dtype=float) for name, _, pos in JOINTS}
CHILDREN = {name: [n for n, p, _ in JOINTS if p == name] for name in NAMES}
END_SITES = {n for n in NAMES if n.endswith("End")}
ORDER = "ZYX"


def world_rest_rotation(name: str) -> Rotation:
    """The joint's rest frame: local X along its (first) bone, local Z as close to +Z as possible."""
    children = CHILDREN[name]
    if not children or name == "Root":
        return Rotation.identity()
    x = APOSE[children[0]] - APOSE[name]
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, 1.0]) - x[2] * x
    if np.linalg.norm(z) < 1e-6:
        z = np.array([1.0, 0.0, 0.0]) - x[0] * x
    z /= np.linalg.norm(z)
    return Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z]))


def frame_angles(frame: int, name: str) -> np.ndarray:
    """Small rotations on top of the rest pose (degrees, ZYX): a gentle sway, 0 in frame 0."""
    if frame == 0:
        return np.zeros(3)
    k = NAMES.index(name)
    return np.array([3.0 * np.sin(k + frame), 2.0 * np.cos(k * 0.5 + frame), 1.5 * np.sin(k * 0.3)])


def write(path: Path, frames: int = 3) -> None:
    rest = {name: world_rest_rotation(name) for name in NAMES}
    lines = ["HIERARCHY"]
    columns: list[str] = []

    def emit(name: str, depth: int) -> None:
        pad = "  " * depth
        parent = PARENT[name]
        parent_rot = rest[parent] if parent else Rotation.identity()
        origin = APOSE[parent] if parent else np.zeros(3)
        offset = parent_rot.inv().apply(APOSE[name] - origin)
        local = (parent_rot.inv() * rest[name]).as_euler(ORDER, degrees=True)
        numbers = " ".join(f"{v:.6f}" for v in (*offset, *local))
        if name in END_SITES:
            lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {numbers}", f"{pad}}}"])
            return
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {numbers}")
        lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
        columns.append(name)
        for child in CHILDREN[name]:
            emit(child, depth + 1)
        lines.append(f"{pad}}}")

    emit("Root", 0)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
    for frame in range(frames):
        row = []
        for name in columns:
            parent = PARENT[name]
            parent_rot = rest[parent] if parent else Rotation.identity()
            origin = APOSE[parent] if parent else np.zeros(3)
            offset = parent_rot.inv().apply(APOSE[name] - origin)
            if name == "Root":
                offset = offset + np.array([0.0, 0.0, 2.0 * frame])  # walks forward 2 cm a frame
            row.extend(f"{v:.6f}" for v in (*offset, *frame_angles(frame, name)))
        lines.append(" ".join(row))
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    write(Path(__file__).with_name("soma_style_apose.bvh"))
