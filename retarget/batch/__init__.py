"""Batch retargeting: a whole mocap library, in parallel, resumable, locally or on Dask.

`run_batch(inputs, BatchOptions(out_dir=...))` finds the clips (files, folders searched
recursively, globs of .bvh / .mcap), skips those whose outputs in OUT_DIR/manifest.json are
up to date, retargets the others in worker processes (or on a Dask cluster), and writes
OUT_DIR/summary.csv and OUT_DIR/summary.json with one record per clip. One batch at a time
writes into a folder (`OutputLock`); a worker that dies costs only its own clip (`WorkerPool`).
"""

from .discover import CLIP_SUFFIXES, Clip, discover_clips
from .job import ClipJob, Status, process_clip
from .lock import OutputLock, OutputLockedError
from .manifest import Manifest, file_sha256
from .pool import WorkerPool
from .progress import LineProgress, NullProgress, make_progress
from .run import FORMATS, BatchOptions, BatchReport, batch_settings, parse_formats, run_batch
from .summary import exit_code, format_table, print_table, to_json, write_summary

__all__ = [
    "CLIP_SUFFIXES",
    "FORMATS",
    "BatchOptions",
    "BatchReport",
    "Clip",
    "ClipJob",
    "LineProgress",
    "Manifest",
    "NullProgress",
    "OutputLock",
    "OutputLockedError",
    "Status",
    "WorkerPool",
    "batch_settings",
    "discover_clips",
    "exit_code",
    "file_sha256",
    "format_table",
    "make_progress",
    "parse_formats",
    "print_table",
    "process_clip",
    "run_batch",
    "to_json",
    "write_summary",
]
