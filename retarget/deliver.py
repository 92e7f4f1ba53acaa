"""Run -> validate -> write of one clip: what `retarget run` does, and each clip of `retarget batch`.

`run_validate_write` retargets a clip, validates the result physically when asked (a
validation that cannot run gives the verdict "error" and its reason; the finished result is
still written), and writes every output (the format follows each path's extension, all or
nothing). `Delivery.to_dict` is the JSON document of `retarget run --json`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import RetargetError
from .export import write_outputs
from .pipeline import LoadedTarget, RunOptions, RunOutput, retarget_clip
from .summary import RunSummary


@dataclass(frozen=True)
class WriteOptions:
    """How outputs are written: MCAP message encoding ("protobuf" or "json"), whether MCAP
    outputs carry the scaled source, and the frame rate the robot layouts are resampled to
    (None: the clip's)."""

    mcap_encoding: str = "protobuf"
    mcap_source: bool = False
    fps: float | None = None


@dataclass(frozen=True)
class ValidateOptions:
    """Whether and how the result is validated (`retarget validate`): assist: the rollout may
    help the root (rollout.assist); physics_output: where the rollout's motion is written (.npz)."""

    validate: bool = False
    assist: bool = False
    physics_output: Path | None = None

    @property
    def wanted(self) -> bool:
        return self.validate or self.assist or self.physics_output is not None


@dataclass(frozen=True, eq=False)
class Delivery:
    """A clip retargeted, validated and written.

    run: the run's output (result, summary, tree). validation: the verdict document of
    `retarget validate` (None: not validated; {"verdict": "error", "error": ...} when the check
    could not run); validation_error: that error. written: the output files written;
    physics_output: where the rollout's motion was asked to go (not written when the check
    could not run).
    """

    run: RunOutput
    validation: dict[str, Any] | None
    validation_error: RetargetError | None
    written: tuple[Path, ...]
    physics_output: Path | None = None

    @property
    def summary(self) -> RunSummary:
        return self.run.summary

    @property
    def verdict(self) -> str | None:
        """ "pass", "fail" or "error"; None when not validated."""
        return None if self.validation is None else self.validation["verdict"]

    def to_dict(self) -> dict:
        """The run summary with the verdict, the outputs and the physics output file."""
        out = self.run.summary.to_dict()
        if self.validation is not None:
            out["validation"] = self.validation
        out["outputs"] = [str(p) for p in self.written]
        if self.physics_output is not None:
            out["physics_output"] = str(self.physics_output)
        return out


def write_physics_output(path: Path, result, report, model_path: str) -> None:
    """Save the rollout's simulated motion as a result NPZ (atomically)."""
    from .mjcf import load_model
    from .result import save_npz
    from .validation.physics_output import physics_result

    save_npz(path, physics_result(result, report, load_model(model_path)))


def validate_run(
    result, options: RunOptions, checks: ValidateOptions
) -> tuple[dict, dict | None, RetargetError | None]:
    """(verdict document, per-frame metrics, error) of `retarget validate` on a fresh result, on
    the run's target with the run's map; an error that stops the check becomes the verdict "error"."""
    from .validation import ValidationConfig, Verdict, per_frame_metrics, to_json, validate_result

    try:
        report, facts = validate_result(
            result, options.target, ValidationConfig().with_assist(checks.assist), map_path=options.map_path
        )
    except RetargetError as exc:
        return {"verdict": Verdict.ERROR.value, "error": str(exc)}, None, exc
    if checks.physics_output is not None:
        write_physics_output(checks.physics_output, result, report, facts["target_model"])
    return to_json(report, per_frame=False), per_frame_metrics(report), None


def run_validate_write(
    clip: str | Path | None,
    options: RunOptions,
    outputs: Sequence[str | Path],
    checks: ValidateOptions = ValidateOptions(),
    writing: WriteOptions = WriteOptions(),
    *,
    target: LoadedTarget | None = None,
    before_solve: Callable[[], object] | None = None,
    progress: Callable[[], AbstractContextManager] = nullcontext,
) -> Delivery:
    """Retarget `clip` (`retarget_clip`), validate it (`checks`), write `outputs` (`writing`).

    target, before_solve: as in `retarget_clip`. progress: a context (a progress reporter)
    entered around the run and around the validation.
    """
    with progress():
        run = retarget_clip(clip, options, before_solve=before_solve, target=target)
    validation, per_frame, error = None, None, None
    if checks.wanted:
        with progress():
            validation, per_frame, error = validate_run(run.result, options, checks)
    mcap = {"encoding": writing.mcap_encoding, "include_source": writing.mcap_source, "validation": per_frame}
    written = write_outputs(run.result, run.tree, outputs, mcap_options=mcap, fps=writing.fps)
    return Delivery(
        run=run,
        validation=validation,
        validation_error=error,
        written=tuple(written),
        physics_output=checks.physics_output,
    )
