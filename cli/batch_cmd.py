"""`retarget batch INPUT... -o OUT_DIR`: a whole library of clips, in parallel and resumable."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from retarget.batch import BatchOptions, make_progress, parse_formats, print_table, run_batch, to_json
from retarget.errors import RetargetError

from .main import add_command
from .options import add_reader_options, add_run_options, run_options_from_args

DESCRIPTION = """\
Retarget every clip of INPUT (files, folders searched recursively, or glob patterns of .bvh and
.mcap clips) with the options of `retarget run`, in parallel worker processes. Outputs mirror the
input tree: OUT_DIR/<path relative to the input folder, without extension>.<format>; a file given
directly becomes OUT_DIR/<stem>.<format> (clashing names get -2, -3, ...).

OUT_DIR/manifest.json records the hashes of each clip's input, options and outputs: a second run
skips clips whose outputs exist and match (--force redoes them). OUT_DIR/summary.csv and
summary.json hold one row per clip. One bad clip never stops the others. --physics-output also
writes each clip's simulated motion (the physics rollout of `retarget validate`) as
OUT_DIR/<name>.physics.npz, listed and resumed like the other outputs.

A worker process that dies (out of memory, a crash) costs only its clip, which is retried once.
One batch at a time writes into OUT_DIR (a lock file; a second batch stops with exit code 2).

Exit code: 0 all clips passed, 1 some clip failed validation (--validate), 2 some clip could not
be processed (2 wins over 1) or the batch could not start, 130 interrupted (finished outputs are
kept, the rest is removed)."""


def formats_arg(text: str) -> tuple[str, ...]:
    """argparse type of --format (a usage error, not a traceback, for a bad name)."""
    try:
        return parse_formats(text)
    except RetargetError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def register(subparsers) -> None:
    parser = add_command(
        subparsers, "batch", help="retarget many clips in parallel (resumable)", description=DESCRIPTION
    )
    parser.add_argument("inputs", nargs="+", metavar="INPUT", help="clip file, folder or glob pattern")
    parser.add_argument("-o", "--out-dir", type=Path, required=True, metavar="OUT_DIR", help="output folder")
    parser.add_argument(
        "--format",
        type=formats_arg,
        default="npz",
        metavar="FORMATS",
        help="comma-separated output formats among npz, bvh, mcap",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="worker processes (0: one clip after the other in this process)",
    )
    parser.add_argument("--force", action="store_true", help="redo clips whose outputs are up to date")
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead of local workers "
        "(needs pip install retarget[distributed]; paths must be visible to the workers)",
    )
    add_reader_options(parser)
    add_run_options(parser)
    parser.add_argument(
        "--physics-output",
        action="store_true",
        help="also write each clip's simulated motion (the physics rollout, as `retarget validate "
        "--physics-output`) as OUT_DIR/<name>.physics.npz; its verdict goes in the summary",
    )
    parser.add_argument(
        "--assist",
        action="store_true",
        help="let the rollout help the root with a penalised residual wrench and report the help "
        "needed (rollout.assist)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object instead of a table")
    parser.set_defaults(handler=run)


def run(args) -> int:
    options = BatchOptions(
        out_dir=args.out_dir,
        formats=args.format,
        run=run_options_from_args(args),
        validate=args.validate,
        mcap_encoding=args.mcap_encoding,
        mcap_source=args.mcap_source,
        workers=args.workers,
        force=args.force,
        scheduler=args.scheduler,
        physics_output=args.physics_output,
        assist=args.assist,
    )
    report = run_batch(args.inputs, options, progress=make_progress(sys.stderr))
    if args.json:
        print(json.dumps(to_json(report.records, report.elapsed_s)))
    else:
        print_table(report.records, report.elapsed_s)
        print(f"wrote {report.summary_csv} and {report.summary_json}")
    return report.exit_code
