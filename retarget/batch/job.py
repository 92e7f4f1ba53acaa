"""One clip of a batch: retarget it, write its outputs, return a small JSON-ready record.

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

from ..errors import RetargetError
from ..export import write_outputs
from ..pipeline import RunOptions, retarget_clip
from ..resources import skeleton_path
from .targets import target_for
from .manifest import file_sha256
from ..validation.verdict import Verdict


class Status:
    """Values of a record's "status"."""

    OK = "ok"
    FAILED_VALIDATION = "failed_validation"
    ERROR = "error"
    SKIPPED = "skipped"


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


def summary_fields(summary: dict) -> dict:
    """Flat record fields from a run summary: skate per foot, effector error median / p95."""
    out = {"frames": summary["frames"], "fps": round(float(summary["fps"]), 6)}
    for foot, values in summary.get("feet", {}).items():
        out[f"skate_{foot}_source_cm_s"] = values["skate_source_cm_s"]
        out[f"skate_{foot}_result_cm_s"] = values["skate_result_cm_s"]
    for effector, values in summary.get("effector_error", {}).items():
        out[f"error_{effector}_median_mm"] = values["median_mm"]
        out[f"error_{effector}_p95_mm"] = values["p95_mm"]
    out["solved_fraction"] = summary.get("solved_fraction")
    from .summary import foot_geometry_fields  # summary imports this module's Status

    out.update(foot_geometry_fields(summary))
    return out


def _validate(result, target: str | None, assist: bool = False, physics_path: Path | None = None) -> tuple[dict, dict]:
    """(verdict dict, per-frame metrics) as `retarget run --validate` computes them; with
    `physics_path`, the rollout's simulated motion is saved there (a result NPZ)."""
    from ..validation import ValidationConfig, per_frame_metrics, to_json, validate_result

    report, facts = validate_result(result, target, ValidationConfig().with_assist(assist))
    if physics_path is not None:
        from ..mjcf import load_model
        from ..result import save_npz
        from ..validation.physics_output import physics_result

        save_npz(physics_path, physics_result(result, report, load_model(facts["target_model"])))
    return to_json(report, per_frame=False), per_frame_metrics(report)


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
        run = retarget_clip(job.source, job.options, target=target)
        record.update(summary_fields(run.summary))
        per_frame = None
        staged = staged_paths(job)
        Path(job.staging).mkdir(parents=True, exist_ok=True)
        if job.physics_output or job.assist:
            verdict, per_frame = _validate(run.result, job.options.target, assist=job.assist,
                                           physics_path=staged[-1] if job.physics_output else None)
        elif job.validate:
            verdict, per_frame = _validate(run.result, job.options.target)
        if job.validate or job.physics_output or job.assist:
            record["validation"] = verdict["verdict"]
            record["validation_failed"] = list(verdict.get("failed", []))
        mcap = {"encoding": job.mcap_encoding, "include_source": job.mcap_source, "validation": per_frame}
        write_outputs(run.result, run.tree, staged[:len(staged) - int(job.physics_output)], mcap_options=mcap)
        out_dir = Path(job.out_dir)
        record["outputs"] = {Path(final).relative_to(out_dir).as_posix(): file_sha256(tmp)
                             for tmp, final in zip(staged, job.outputs)}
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
