"""One clip of a batch: retarget, validate and write it (`deliver.run_validate_write`, as
`retarget run` does), return a small JSON-ready record.

`process_clip` is the work function sent to local worker processes and to Dask workers alike;
it never raises for a bad clip (the record says "error" and why), so one bad clip never stops
the others. It writes the outputs into the job's staging folder only; the batch process
publishes them (`publish`: renames them into place) after it has recorded them in the manifest,
so a worker that outlives its batch, or a batch killed outright, leaves no output in the tree
that the manifest does not list, and nothing half-written.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..deliver import ValidateOptions, WriteOptions, run_validate_write
from ..errors import RetargetError
from ..options import RunOptions
from ..resources import skeleton_path
from ..summary import RunSummary
from ..validation.verdict import Verdict
from .manifest import file_sha256
from .summary import Status, foot_geometry_fields
from .targets import target_for


@dataclass(frozen=True)
class ClipJob:
    """Everything a worker needs for one clip (picklable, no open resources).

    name: the clip's output name (see `discover.Clip`); source: clip file; outputs: final
    output files (absolute, extension = format; with physics_output the last one is the
    simulated motion, `<name>.physics.npz`); out_dir: the batch's output folder (output paths in
    the record are relative to it); staging: a private folder for the temporary files.
    physics_output: also write the physics rollout's simulated motion (`retarget validate
    --physics-output`); assist: the rollout may help the root (`--assist`).
    """

    name: str
    source: str
    outputs: tuple[str, ...]
    out_dir: str
    staging: str
    options: RunOptions = field(default_factory=RunOptions)
    validate: bool = False
    mcap_encoding: str = "protobuf"
    mcap_source: bool = False
    physics_output: bool = False
    assist: bool = False


PHYSICS_SUFFIX = "physics.npz"


def staged_paths(job: ClipJob) -> list[Path]:
    """Where the worker writes each of `job.outputs` (same order)."""
    return [Path(job.staging) / Path(path).name for path in job.outputs]


def failure_record(job: ClipJob, message: str) -> dict:
    return {"clip": job.name, "source": job.source, "status": Status.ERROR, "message": message}


def one_line(text: str) -> str:
    return " ".join(str(text).split())


def error_message(exc: BaseException) -> str:
    """A RetargetError's own message; anything else as "ExceptionType: message"."""
    if isinstance(exc, RetargetError):
        return one_line(str(exc))
    return one_line(f"{type(exc).__name__}: {exc}")


def summary_fields(summary: RunSummary) -> dict:
    """Flat record fields from a run summary: skate per foot, effector error median / p95."""
    out = {"frames": summary.frames, "fps": round(float(summary.fps), 6)}
    for foot, skate in summary.feet.items():
        out[f"skate_{foot}_source_cm_s"] = skate.skate_source_cm_s
        out[f"skate_{foot}_result_cm_s"] = skate.skate_result_cm_s
    for effector, error in summary.effector_error.items():
        out[f"error_{effector}_median_mm"] = error.median_mm
        out[f"error_{effector}_p95_mm"] = error.p95_mm
    out["solved_fraction"] = summary.solved_fraction
    out.update(foot_geometry_fields(summary.foot_geometry, summary.hinge_jumps))
    return out


def publish(job: ClipJob) -> None:
    """Rename the worker's staged files onto `job.outputs` and remove the staging folder
    (in the batch process, after the manifest lists them)."""
    try:
        for staged, final in zip(staged_paths(job), map(Path, job.outputs)):
            final.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staged, final)
    finally:
        shutil.rmtree(job.staging, ignore_errors=True)


def discard(job: ClipJob) -> None:
    """Remove what the worker staged (a clip that failed, or did not come back)."""
    shutil.rmtree(job.staging, ignore_errors=True)


def process_clip(job: ClipJob) -> dict:
    """Retarget one clip and write its outputs into `job.staging`; the record of how it went
    (see `summary.COLUMNS`), with "outputs": {path relative to out_dir: sha256} when it worked."""
    started = time.perf_counter()
    record: dict = {"clip": job.name, "source": job.source, "status": Status.ERROR, "message": ""}
    try:
        target = target_for(job.options.target or skeleton_path(), job.options.target_up, job.options.map_path)
        staged = staged_paths(job)
        Path(job.staging).mkdir(parents=True, exist_ok=True)
        physics = Path(staged[-1]) if job.physics_output else None  # the last staged path (`staged_paths`)
        checks = ValidateOptions(validate=job.validate, assist=job.assist, physics_output=physics)
        done = run_validate_write(
            job.source,
            job.options,
            staged[: len(staged) - int(job.physics_output)],
            checks,
            WriteOptions(mcap_encoding=job.mcap_encoding, mcap_source=job.mcap_source),
            target=target,
        )
        record.update(summary_fields(done.summary))
        if done.validation_error is not None:  # a clip whose check cannot run is an error of the batch
            raise done.validation_error
        if done.validation is not None:
            record["validation"] = done.verdict
            record["validation_failed"] = list(done.validation.get("failed", []))
        out_dir = Path(job.out_dir)
        record["outputs"] = {
            Path(final).relative_to(out_dir).as_posix(): file_sha256(tmp) for tmp, final in zip(staged, job.outputs)
        }
        failed = job.validate and record["validation"] != Verdict.PASS
        record["status"] = Status.FAILED_VALIDATION if failed else Status.OK
        if failed:
            record["message"] = "validation failed: " + ", ".join(record["validation_failed"])
    except Exception as exc:  # one bad clip must not stop the batch: report it instead
        record["status"] = Status.ERROR
        record["message"] = error_message(exc)
        record.pop("outputs", None)
        discard(job)
    record["time_s"] = round(time.perf_counter() - started, 3)
    if record.get("frames"):
        record["frames_per_s"] = round(record["frames"] / max(record["time_s"], 1e-9), 1)
    return record
