"""`run_batch`: discover clips, skip the up-to-date ones, run the rest, write the summary.

One batch at a time writes into an output folder (`lock.OutputLock`). Workers write into a
staging folder private to the batch; this process records each finished clip in the manifest
first and then renames its outputs into place, so whenever the batch stops (Ctrl-C, SIGKILL,
a power cut) every output in the tree is one the manifest lists. Staging folders left by a
batch that was killed are removed by the next one.
"""

from __future__ import annotations

import os
import shutil
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from .. import __version__
from ..errors import RetargetError
from ..pipeline import RunOptions
from ..resources import skeleton_path
from .discover import Clip, discover_clips
from .job import PHYSICS_SUFFIX, ClipJob, Status, discard, error_message, publish
from .lock import OutputLock
from .manifest import Manifest, file_sha256, settings_digest
from .progress import NullProgress, ProgressSink
from .runner import run_jobs
from .summary import exit_code, write_summary
from .warmup import ensure_compiled

FORMATS = ("npz", "bvh", "mcap")
MCAP_ENCODINGS = ("protobuf", "json")
STAGING_PREFIX = ".retarget-partial"


def parse_formats(text: str) -> tuple[str, ...]:
    """ "npz,bvh" -> ("npz", "bvh"); each once, in the order given."""
    formats = []
    for item in text.split(","):
        fmt = item.strip().lower().lstrip(".")
        if not fmt:
            continue
        if fmt not in FORMATS:
            raise RetargetError(f"unknown output format {item.strip()!r}; valid: {', '.join(FORMATS)}")
        if fmt not in formats:
            formats.append(fmt)
    if not formats:
        raise RetargetError(f"no output format given; valid: {', '.join(FORMATS)}")
    return tuple(formats)


@dataclass(frozen=True)
class BatchOptions:
    """How a batch runs.

    out_dir: output folder (created). formats: any of "npz", "bvh", "mcap". run: the options of
    every clip (as `retarget run`). validate: validate each result (`retarget run --validate`).
    workers: local worker processes (None: os.cpu_count(); 0: in this process, one after the
    other). force: redo clips that are up to date. scheduler: Dask scheduler address
    ("tcp://host:8786"); then `workers` is unused. physics_output: also write each clip's
    simulated motion (the physics rollout's, as `retarget validate --physics-output`) beside its
    result, as OUT_DIR/<name>.physics.npz; assist: the rollout may help the root (its verdict
    and physics output then say how much help the clip needed).
    """

    out_dir: Path
    formats: tuple[str, ...] = ("npz",)
    run: RunOptions = field(default_factory=RunOptions)
    validate: bool = False
    mcap_encoding: str = "protobuf"
    mcap_source: bool = False
    workers: int | None = None
    force: bool = False
    scheduler: str | None = None
    physics_output: bool = False
    assist: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "out_dir", Path(self.out_dir))
        object.__setattr__(self, "formats", parse_formats(",".join(self.formats)))
        if self.workers is not None and self.workers < 0:
            raise RetargetError(f"workers must be >= 0 (0: run in this process), got {self.workers}")
        if self.mcap_encoding not in MCAP_ENCODINGS:
            raise RetargetError(f"unknown MCAP encoding {self.mcap_encoding!r}; valid: {', '.join(MCAP_ENCODINGS)}")

    @property
    def worker_count(self) -> int:
        return (os.cpu_count() or 1) if self.workers is None else self.workers


@dataclass(frozen=True)
class BatchReport:
    """records: one per clip, in discovery order (see `summary.columns`); elapsed_s: wall time
    of the batch [s]; summary_csv / summary_json: the files written."""

    records: tuple[dict, ...]
    elapsed_s: float
    summary_csv: Path
    summary_json: Path

    @property
    def exit_code(self) -> int:
        return exit_code(self.records)


def _optional_sha256(path: str | Path | None) -> str | None:
    return file_sha256(path) if path is not None and Path(path).is_file() else None


def batch_settings(options: BatchOptions) -> dict:
    """Everything besides the input bytes that shapes a clip's outputs (hashed in the manifest)."""
    target = options.run.target or skeleton_path()
    if not Path(target).is_file():
        raise RetargetError(f"{target}: target model not found")
    return {
        "tool": f"retarget {__version__}",
        "run": options.run.describe(),
        "formats": list(options.formats),
        "validate": options.validate,
        "mcap_encoding": options.mcap_encoding,
        "mcap_source": options.mcap_source,
        "physics_output": options.physics_output,
        "assist": options.assist,
        "target_sha256": file_sha256(target),
        "map_sha256": _optional_sha256(options.run.map_path),
    }


def _absolute_paths(run: RunOptions) -> RunOptions:
    """Target and joint map as absolute paths: workers (Dask ones above all) may run elsewhere."""
    target = Path(run.target or skeleton_path()).resolve()
    map_path = str(Path(run.map_path).resolve()) if run.map_path else None
    return replace(run, target=str(target), map_path=map_path)


def _skipped(previous: dict, clip: Clip) -> dict:
    return {
        **previous,
        "clip": clip.name,
        "source": str(clip.source),
        "status": Status.SKIPPED,
        "previous_status": previous.get("status", Status.OK),
    }


def remove_stale_staging(out_dir: Path) -> None:
    """Staging folders of batches that were killed (call with the folder's lock held)."""
    for folder in out_dir.glob(f"{STAGING_PREFIX}*"):
        shutil.rmtree(folder, ignore_errors=True)


def run_batch(inputs: Sequence[str | Path], options: BatchOptions, progress: ProgressSink | None = None) -> BatchReport:
    """Retarget every clip of `inputs` into `options.out_dir`; see the package docstring.

    Raises OutputLockedError (a RetargetError) when another batch is writing into out_dir."""
    started = time.perf_counter()
    progress = progress or NullProgress()
    clips = discover_clips(inputs, exclude=options.out_dir)
    options = replace(options, run=_absolute_paths(options.run))
    settings_sha256 = settings_digest(batch_settings(options))
    options.out_dir.mkdir(parents=True, exist_ok=True)
    out_dir = options.out_dir.resolve()
    with OutputLock(out_dir):
        remove_stale_staging(out_dir)
        staging = out_dir / f"{STAGING_PREFIX}-{uuid.uuid4().hex[:12]}"
        try:
            records = _run_locked(clips, options, out_dir, staging, settings_sha256, progress)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        ordered = tuple(records[clip.name] for clip in clips)
        elapsed = time.perf_counter() - started
        csv_path, json_path = write_summary(out_dir, ordered, elapsed)
    return BatchReport(ordered, elapsed, csv_path, json_path)


def _run_locked(
    clips: list[Clip], options: BatchOptions, out_dir: Path, staging: Path, settings_sha256: str, progress: ProgressSink
) -> dict[str, dict]:
    """The records of every clip by name: skipped ones from the manifest, the others run."""
    manifest = Manifest.load(out_dir)
    records: dict[str, dict] = {}
    pending: list[tuple[ClipJob, str, int]] = []
    for index, clip in enumerate(clips):
        input_sha256 = file_sha256(clip.source)
        previous = None if options.force else manifest.current_record(clip.name, input_sha256, settings_sha256)
        if previous is not None:
            records[clip.name] = _skipped(previous, clip)
            continue
        formats = options.formats + ((PHYSICS_SUFFIX,) if options.physics_output else ())
        job = ClipJob(
            name=clip.name,
            source=str(clip.source),
            outputs=tuple(str(clip.output(out_dir, fmt)) for fmt in formats),
            out_dir=str(out_dir),
            staging=str(staging / f"{index:06d}"),
            options=options.run,
            validate=options.validate,
            mcap_encoding=options.mcap_encoding,
            mcap_source=options.mcap_source,
            physics_output=options.physics_output,
            assist=options.assist,
        )
        pending.append((job, input_sha256, clip.source.stat().st_size))
    # Longest clips first: the pool then ends with short ones and its workers finish together.
    pending.sort(key=lambda item: -item[2])
    facts = {job.name: (input_sha256, size) for job, input_sha256, size in pending}

    def on_done(job: ClipJob, record: dict) -> None:
        if record["status"] in (Status.OK, Status.FAILED_VALIDATION):
            # Listed first, renamed into place second: no moment has an output the manifest lacks.
            manifest.record(
                job.name, job.source, facts[job.name][0], settings_sha256, record.get("outputs", {}), record
            )
            manifest.save()
            try:
                publish(job)
            except OSError as exc:
                record = {
                    **record,
                    "status": Status.ERROR,
                    "outputs": {},
                    "message": f"could not move the outputs into place: {error_message(exc)}",
                }
                manifest.forget(job.name)
                manifest.save()
        else:
            discard(job)
            manifest.forget(job.name)
            manifest.save()
        records[job.name] = record
        progress.advance(record, facts[job.name][1])

    if pending and not options.scheduler:
        ensure_compiled(getattr(progress, "note", None))  # sinks written before `note` lack it
    progress.start(len(pending), sum(size for _, _, size in pending))
    try:
        run_jobs([job for job, _, _ in pending], on_done, options.worker_count, options.scheduler)
    finally:
        progress.close()
    return records
