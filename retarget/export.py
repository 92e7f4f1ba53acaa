"""A result's target motion as a source-style `Motion`, and writing outputs by file extension."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .atomic import check_distinct, check_writable
from .errors import OutputPathError, OutputWriteError, RetargetError
from .mjcf import KinematicTree
from .result import RetargetResult, save_npz
from .skeleton import Motion, Skeleton

OUTPUT_FORMATS = (".npz", ".bvh", ".mcap", ".csv")
#: Name endings of the robot-learning layouts (see retarget/io/robot_csv.py, tracking_npz.py).
TRACKING_SUFFIX = ".tracking.npz"


def output_kind(path: Path) -> str:
    """ "result", "bvh", "mcap", "robot_csv" or "tracking" for an output path."""
    name = path.name.lower()
    if name.endswith(TRACKING_SUFFIX):
        return "tracking"
    return {".npz": "result", ".bvh": "bvh", ".mcap": "mcap", ".csv": "robot_csv"}[path.suffix.lower()]


def moving_bodies(tree: KinematicTree) -> list[int]:
    """Bodies below the root moving body (the first body with a joint), in tree order."""
    jointed = [b for b in range(1, tree.num_bodies) if tree.body_jntnum[b] > 0]
    if not jointed:
        raise RetargetError("the target model has no joints: nothing to export")
    root = tree.chain_to_world(jointed[0])[-2]  # the world's child it hangs from
    return [int(b) for b in tree.subtree(root)]


def result_to_motion(result: RetargetResult, tree: KinematicTree) -> Motion:
    """The result as a Motion whose joints are the target's bodies.

    Each joint frame is the MuJoCo body frame: offsets are `body_pos` in the parent body frame,
    local rotations are parent^-1 * body world rotations (so `body_quat` rest rotations are kept).
    """
    bodies = moving_bodies(tree)
    index = {b: i for i, b in enumerate(bodies)}
    parents = [-1] + [index[int(tree.body_parent[b])] for b in bodies[1:]]
    skeleton = Skeleton(
        names=tuple(tree.body_names[b] for b in bodies),
        parents=np.array(parents, dtype=np.int64),
        offsets=np.array([np.zeros(3)] + [tree.body_pos[b] for b in bodies[1:]]),
    )
    world = Rotation.from_quat(result.body_quat[:, bodies].reshape(-1, 4), scalar_first=True)
    world_q = world.as_quat(scalar_first=True).reshape(result.num_frames, len(bodies), 4)
    local = np.empty_like(world_q)
    local[:, 0] = world_q[:, 0]
    for i in range(1, len(bodies)):
        parent = Rotation.from_quat(world_q[:, parents[i]], scalar_first=True)
        child = Rotation.from_quat(world_q[:, i], scalar_first=True)
        local[:, i] = (parent.inv() * child).as_quat(canonical=True, scalar_first=True)
    return Motion(
        skeleton=skeleton, fps=result.fps, root_translation=result.body_pos[:, bodies[0]], local_rotations=local
    )


def check_output_paths(paths: Sequence[str | Path], inputs: Sequence[str | Path] = ()) -> list[Path]:
    """Check outputs before any work is done: known extensions, each writable where asked
    (`retarget.atomic.check_writable`), none given twice, none equal to an input."""
    out = []
    for path in paths:
        path = check_writable(path)  # first: a folder named without a suffix is a folder
        if path.suffix.lower() not in OUTPUT_FORMATS:
            raise OutputPathError(
                path, f"unknown output format {path.suffix or '(none)'!r}; valid: {', '.join(OUTPUT_FORMATS)}"
            )
        out.append(path)
    check_distinct(out, inputs)
    return out


def write_outputs(
    result: RetargetResult,
    tree: KinematicTree,
    paths: Sequence[str | Path],
    mcap_options: dict | None = None,
    bvh_options: dict | None = None,
    fps: float | None = None,
) -> list[Path]:
    """Write `result` to every path, the format following its extension; returns the paths.

    `.csv` and `*.tracking.npz` are the robot-learning layouts; `fps` resamples them (slerp for
    rotations); the other formats keep the clip's frame rate. All or nothing: when one output
    fails, those already written by this call are removed.
    """
    written: list[Path] = []
    try:
        for path in check_output_paths(paths):
            _write_one(result, tree, path, mcap_options, bvh_options, fps)
            written.append(path)
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise
    return written


def _write_one(
    result: RetargetResult,
    tree: KinematicTree,
    path: Path,
    mcap_options: dict | None,
    bvh_options: dict | None,
    fps: float | None,
) -> None:
    suffix = path.suffix.lower()
    kind = output_kind(path)
    try:
        if kind in ("robot_csv", "tracking"):
            from .io.resample import resample_qpos

            qpos = result.qpos if fps is None else resample_qpos(tree, result.qpos, result.fps, fps)
            rate = result.fps if fps is None else float(fps)
            if kind == "robot_csv":
                from .io.robot_csv import save_robot_csv

                save_robot_csv(path, tree, qpos)
            else:
                from .io.tracking_npz import save_tracking_npz

                save_tracking_npz(path, tree, qpos, rate)
        elif suffix == ".npz":
            save_npz(path, result)
        elif suffix == ".bvh":
            from .io.bvh import save_bvh

            motion = result_to_motion(result, tree)
            save_bvh(path, motion.skeleton, motion, **(bvh_options or {}))
        else:
            from .io.mcap import write_result_mcap

            write_result_mcap(path, result, **(mcap_options or {}))
    except OSError as exc:  # the MCAP writer's own temporary file (disk full, I/O error)
        raise OutputWriteError(path, exc.strerror or str(exc)) from None
