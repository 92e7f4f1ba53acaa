"""`validate`: run every check on a trajectory and give the verdict."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from ..errors import InvariantError
from .config import ValidationConfig
from .dynamic import dynamic_checks, smooth_derivatives
from .kinematic import kinematic_checks, kinematic_pass
from .prepared import prepare
from .report import ValidationReport
from .rollout import run_rollout
from .verdict import Verdict, checks


def validate(
    model: mujoco.MjModel,
    qpos: np.ndarray,
    fps: float,
    contacts: np.ndarray | None = None,
    config: ValidationConfig | None = None,
    *,
    feet: tuple[int, int] | None = None,
    roles: dict[str, str] | None = None,
) -> ValidationReport:
    """Validate a motion on `model`.

    qpos: (F, nq) generalised positions in the model's qpos order; fps [1/s];
    contacts: (F, 2) bool, left/right foot planted (None: detected from foot height);
    feet: body ids (left, right), or roles {"left_ankle": name, ...}, to override the foot search.
    """
    config = config or ValidationConfig()
    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim != 2 or qpos.shape[0] < 1 or qpos.shape[1] != model.nq:
        raise InvariantError("qpos", f"shape (F>=1, nq={model.nq})", f"shape {qpos.shape}")
    if not np.all(np.isfinite(qpos)):
        raise InvariantError("qpos", "finite values", "NaN or infinite entries")
    if not (np.isfinite(fps) and fps > 0):
        raise InvariantError("fps", "a positive frame rate", repr(fps))
    if contacts is not None:
        contacts = np.asarray(contacts, dtype=bool)
        if contacts.shape != (qpos.shape[0], 2):
            raise InvariantError("contacts", f"shape ({qpos.shape[0]}, 2)", f"shape {contacts.shape}")

    seconds = {}
    start = time.perf_counter()
    prep = prepare(model, feet, roles)
    kp = kinematic_pass(prep, qpos)
    kin = kinematic_checks(prep, kp, qpos, fps, contacts, config.kinematic)
    seconds["kinematic"] = time.perf_counter() - start
    start = time.perf_counter()
    dyn = dynamic_checks(prep, kp, qpos, fps, kin.contacts, config.dynamic)
    seconds["dynamic"] = time.perf_counter() - start
    roll = None
    if config.rollout.enabled:
        start = time.perf_counter()
        d = config.dynamic
        qvel, qacc = smooth_derivatives(kp.dq, fps, d.smoothing_window_s, d.smoothing_polyorder)
        roll = run_rollout(
            prep,
            kp,
            qpos,
            qvel,
            qacc,
            fps,
            config.rollout,
            friction=d.friction,
            cone_edges=d.cone_edges,
            smoothing_window_s=d.smoothing_window_s,
            smoothing_polyorder=d.smoothing_polyorder,
        )
        seconds["rollout"] = time.perf_counter() - start

    found = checks(kin, dyn, roll, config, free_root=prep.has_free_root)
    failed = tuple(c.name for c in found if not c.passed)
    return ValidationReport(
        verdict=Verdict.of(found),
        failed=failed,
        checks=found,
        frames=int(qpos.shape[0]),
        fps=float(fps),
        feet=(prep.body_names[prep.feet[0]], prep.body_names[prep.feet[1]]),
        kinematic=kin,
        dynamic=dyn,
        rollout=roll,
        seconds=seconds,
        model={
            "nq": int(model.nq),
            "nv": int(model.nv),
            "nu": int(model.nu),
            "mass_kg": prep.mass_kg,
            "timestep_s": float(model.opt.timestep),
            "free_root": prep.has_free_root,
        },
    )
