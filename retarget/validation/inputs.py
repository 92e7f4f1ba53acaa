"""From a file written by `retarget run` to a validation: result, target model, roles."""

from __future__ import annotations

import hashlib
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ModelError, ParseError, RetargetError
from ..io.limits import regular_file_problem
from ..mjcf import KinematicTree, prepare_target
from ..result import RetargetResult, load_npz
from .config import ValidationConfig
from .feet import roles_from_sidecar
from .pipeline import validate
from .report import ValidationReport


def load_result_file(path: str | Path) -> RetargetResult:
    """Read a result NPZ; an MCAP result is refused with a clear message (see below)."""
    path = Path(path)
    if not path.exists():
        raise ParseError(path, "no such result file")
    problem = regular_file_problem(path)  # a FIFO would block on opening
    if problem is not None:
        raise ParseError(path, problem)
    suffix = path.suffix.lower()
    if suffix == ".mcap":
        # The MCAP a run writes carries body transforms for viewing, not the model's qpos, and
        # retarget.io.mcap offers no reader for results; the NPZ is the exact record.
        raise ParseError(
            path,
            "validating an MCAP result is not supported (it holds body transforms, "
            "not the joint trajectory); validate the run's .npz result instead",
        )
    if suffix != ".npz":
        raise ParseError(path, f"expected a retarget result (.npz), got a {suffix or 'suffix-less'} file")
    return load_npz(path)


def resolve_target(result: RetargetResult, target: str | Path | None = None) -> Path:
    """The MJCF to validate on: `target` if given, else the result's own target model (also
    looked up among the bundled skeletons by file name when its stored path is gone)."""
    if target is not None:
        path = Path(target)
        if not path.is_file():
            raise ModelError(f"{path}: no such MJCF file")
        return path
    stored = Path(result.target_model) if result.target_model else None
    if stored is not None and stored.is_file():
        return stored
    if stored is not None:
        from ..resources import skeletons_dir

        bundled = skeletons_dir() / stored.name
        if bundled.is_file():
            return bundled
    raise ModelError(f"the result's target model {result.target_model!r} is not found; pass --target MJCF")


def target_roles(model: mujoco.MjModel, path: Path, map_path: str | Path | None = None) -> dict[str, str]:
    """Roles of the target as `retarget run` sees them: inferred from the model, amended by its
    sidecar and by the `[target]` table of `map_path` (see `retarget.jointmap.load_target_map`).
    A map that cannot be applied is an error; without a map, a model whose roles cannot be
    inferred falls back to the sidecar's `[roles]` (the foot search does the rest). A sidecar
    that cannot be read is an error either way (`JointMapError` naming it), never feet guessed
    from the geometry."""
    from ..jointmap import load_target_map

    tree = KinematicTree.from_model(model, str(path.resolve()))
    if map_path is not None:
        return dict(load_target_map(tree, map_path, model).roles)
    try:
        return dict(load_target_map(tree, None, model).roles)
    except RetargetError:
        return roles_from_sidecar(path)


def validate_result(
    result: RetargetResult,
    target: str | Path | None = None,
    config: ValidationConfig | None = None,
    map_path: str | Path | None = None,
) -> tuple[ValidationReport, dict]:
    """Validate a `RetargetResult` on its target model (or `target`); returns the report and
    facts about the inputs (model path, whether its SHA-256 matches the one the run stored).

    The model is loaded as the run loaded it (a free joint added, turned upright with the up
    axis the run used) and, when it has no floor, one is added at z = 0 for the physics.
    `map_path`: the joint map whose `[target]` table the run used (the feet come from its roles).
    """
    path = resolve_target(result, target)
    prep_info = result.info.get("target_prep", {}) if isinstance(result.info, dict) else {}
    up = prep_info.get("up_axis") if isinstance(prep_info, dict) and not prep_info.get("up_detected", True) else None
    model, prep = prepare_target(path, up, floor=True)
    if result.qpos.shape[1] != model.nq:
        raise ModelError(
            f"{path}: the model has nq={model.nq} but the result's qpos has "
            f"{result.qpos.shape[1]} entries per frame (a result for another model?)"
        )
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    report = validate(
        model,
        result.qpos,
        result.fps,
        np.asarray(result.contacts, bool),
        config,
        roles=target_roles(model, path, map_path),
    )
    facts = {
        "target_model": str(path),
        "target_sha256": digest,
        "sha256_matches_result": bool(result.target_sha256) and digest == result.target_sha256,
        "floor_added": prep.floor_added,
        "free_joint_added": prep.free_joint_added,
    }
    return report, facts
