"""From a file written by `retarget run` to a validation: result, target model, roles."""

from __future__ import annotations

import hashlib
from pathlib import Path

import mujoco
import numpy as np

from ..errors import ModelError, ParseError, RetargetError
from ..io.limits import regular_file_problem
from ..mjcf import KinematicTree, load_model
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
        raise ParseError(path, "validating an MCAP result is not supported (it holds body transforms, "
                               "not the joint trajectory); validate the run's .npz result instead")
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


def target_roles(model: mujoco.MjModel, path: Path) -> dict[str, str]:
    """Roles of the target (its sidecar via retarget.jointmap, else the TOML beside it)."""
    try:
        from ..jointmap import load_target_map
    except ImportError:
        return roles_from_sidecar(path)
    try:
        tree = KinematicTree.from_model(model, str(path.resolve()))
        return dict(load_target_map(tree).roles)
    except RetargetError:
        return roles_from_sidecar(path)


def validate_result(result: RetargetResult, target: str | Path | None = None,
                    config: ValidationConfig | None = None) -> tuple[ValidationReport, dict]:
    """Validate a `RetargetResult` on its target model (or `target`); returns the report and
    facts about the inputs (model path, whether its SHA-256 matches the one the run stored)."""
    path = resolve_target(result, target)
    model = load_model(path)
    if result.qpos.shape[1] != model.nq:
        raise ModelError(f"{path}: the model has nq={model.nq} but the result's qpos has "
                         f"{result.qpos.shape[1]} entries per frame (a result for another model?)")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    report = validate(model, result.qpos, result.fps, np.asarray(result.contacts, bool), config,
                      roles=target_roles(model, path))
    facts = {"target_model": str(path), "target_sha256": digest,
             "sha256_matches_result": bool(result.target_sha256) and digest == result.target_sha256}
    return report, facts
