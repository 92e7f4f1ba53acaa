"""Contact sheets: a retargeted clip rendered on its model beside the scaled source skeleton.

    MUJOCO_GL=egl .venv/bin/python bench/render_models.py OUT_DIR [--models g1,op3] [--clip PATH]
        [--frames 0,40,80,120] [--max-frames 600]

One PNG per model: each column a frame, the model rendered by MuJoCo's offscreen renderer and the
scaled source skeleton (red sticks) drawn beside it, shifted sideways by one model height.
"""

from __future__ import annotations

import argparse
import hashlib
import struct
import sys
import zlib
from pathlib import Path

import mujoco
import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "bench"))

from models_quality import cut  # noqa: E402
from robot_models import BUNDLED, ROBOTS, robot_path  # noqa: E402

from retarget.io import load_clip  # noqa: E402
from retarget.jointmap import load_target_map, resolve_source_map  # noqa: E402
from retarget.mjcf import KinematicTree, prepare_target  # noqa: E402
from retarget.pipeline import RunOptions, retarget_motion  # noqa: E402


def write_png(path: Path, image: np.ndarray) -> None:
    height, width, _ = image.shape
    raw = b"".join(b"\x00" + image[row].tobytes() for row in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )


def add_stick(scene: mujoco.MjvScene, a: np.ndarray, b: np.ndarray, radius: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, radius, a, b)
    scene.ngeom += 1


def render(
    model_path: Path, clip_path: Path, frames: list[int], max_frames: int, size: int = 360, side_deg: float = 0.0
) -> np.ndarray:
    clip = load_clip(clip_path)
    source_map = resolve_source_map(clip.motion)
    model, _ = prepare_target(model_path)
    tree = KinematicTree.from_model(
        model, str(model_path.resolve()), hashlib.sha256(model_path.read_bytes()).hexdigest()
    )
    target_map = load_target_map(tree, None, model)
    out = retarget_motion(
        cut(clip.motion, max_frames), source_map, tree, target_map, model, RunOptions(), str(clip_path)
    )
    result = out.result
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, size, size)
    height = float(np.ptp(result.body_pos[0, 1:, 2])) or 1.0
    from retarget.roles.target import infer_target_roles

    rest = mujoco.MjData(model)
    mujoco.mj_kinematics(model, rest)
    pelvis = tree.body(target_map.roles["pelvis"])
    forward_local = rest.xmat[pelvis].reshape(3, 3).T @ np.array(infer_target_roles(model).forward)
    model.vis.headlight.ambient[:] = 0.5
    model.vis.headlight.diffuse[:] = 0.6
    columns = []
    for f in [f for f in frames if f < result.num_frames]:
        data.qpos[:] = result.qpos[f]
        mujoco.mj_forward(model, data)
        facing = data.xmat[pelvis].reshape(3, 3) @ forward_local
        heading = np.degrees(np.arctan2(facing[1], facing[0])) + side_deg
        right = np.array([np.sin(np.radians(heading)), -np.cos(np.radians(heading)), 0.0])
        camera = mujoco.MjvCamera()
        shift = -1.0 * height * right  # the source stands to the model's right in the picture
        camera.lookat[:] = data.xpos[pelvis] + 0.5 * shift
        camera.lookat[2] = 0.5 * height
        camera.distance = 2.6 * height
        camera.azimuth, camera.elevation = heading + 180.0, -8.0  # in front of the character
        renderer.update_scene(data, camera)
        for j, p in enumerate(result.source_parents):
            if p >= 0:
                add_stick(
                    renderer.scene,
                    result.source_pos[f, p] + shift,
                    result.source_pos[f, j] + shift,
                    0.012 * height,
                    (0.9, 0.2, 0.2, 1.0),
                )
        columns.append(renderer.render())
    renderer.close()
    return np.concatenate(columns, axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--models", default="", help="comma-separated model names (default: all installed)")
    parser.add_argument("--clip", type=Path, default=REPO / "mocap_samples" / "cmu_01_01_walk.bvh")
    parser.add_argument("--frames", default="0,60,120,180", help="frames to show")
    parser.add_argument("--max-frames", type=int, default=600)
    args = parser.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    frames = [int(f) for f in args.frames.split(",")]
    for name in [n for n in (args.models.split(",") if args.models else [*BUNDLED, *ROBOTS]) if n]:
        path = robot_path(name)
        if path is None:
            continue
        front = render(path, args.clip, frames, args.max_frames)
        side = render(path, args.clip, frames, args.max_frames, side_deg=90.0)
        image = np.concatenate([front, side], axis=0)
        target = args.out_dir / f"{name}_{args.clip.stem}.png"
        write_png(target, image)
        print(f"wrote {target}")


if __name__ == "__main__":
    main()
