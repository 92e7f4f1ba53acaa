"""Trajectories with known validation answers, built from a model (shared by test_validation_*)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from retarget.result import RetargetResult, save_npz
from retarget.validation.kinematic import kinematic_pass
from retarget.validation.prepared import prepare

REPO = Path(__file__).resolve().parents[1]
MODELS = {
    "humanoid": REPO / "skeletons" / "humanoid.xml",
    "mujoco_humanoid": REPO / "skeletons" / "mujoco_humanoid.xml",
}
FPS = 60.0
FRAMES = 120  # 2 s


def load(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODELS[name]))


def standing_qpos(model: mujoco.MjModel) -> np.ndarray:
    """qpos0 with the free root lowered or raised so that the lowest geom point is at z = 0."""
    q = model.qpos0.copy()
    points = kinematic_pass(prepare(model), q[None]).points
    q[2] -= points[0, :, 2].min()
    return q


def standing(model: mujoco.MjModel, frames: int = FRAMES) -> np.ndarray:
    return np.tile(standing_qpos(model), (frames, 1))


def planted(frames: int = FRAMES) -> np.ndarray:
    return np.ones((frames, 2), bool)


def make_result(
    model: mujoco.MjModel, model_path: Path | str, qpos: np.ndarray, contacts: np.ndarray, fps: float = FPS
) -> RetargetResult:
    f = qpos.shape[0]
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) or f"body{i}" for i in range(model.nbody))
    joints = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) or f"joint{i}" for i in range(model.njnt))
    return RetargetResult(
        fps=fps,
        qpos=qpos,
        joint_names=joints,
        body_names=names,
        body_parents=model.body_parentid,
        body_pos=np.zeros((f, model.nbody, 3)),
        body_quat=np.tile([1.0, 0, 0, 0], (f, model.nbody, 1)),
        contacts=contacts,
        support=np.full(f, 3),
        effector_names=(),
        effector_error=np.zeros((f, 0)),
        effector_targets=np.zeros((f, 0, 3)),
        target_model=str(model_path),
        target_sha256="",
    )


def write_result(
    tmp_path: Path,
    name: str,
    qpos: np.ndarray | None = None,
    contacts: np.ndarray | None = None,
    file: str = "result.npz",
) -> Path:
    model = load(name)
    qpos = standing(model) if qpos is None else qpos
    contacts = planted(qpos.shape[0]) if contacts is None else contacts
    path = tmp_path / file
    save_npz(path, make_result(model, MODELS[name], qpos, contacts))
    return path
