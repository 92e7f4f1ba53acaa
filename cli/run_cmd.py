"""`retarget run [CLIP]`: retarget a clip onto a MuJoCo model and write NPZ / BVH / MCAP."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from retarget.deliver import ValidateOptions, WriteOptions, run_validate_write
from retarget.export import check_output_paths
from retarget.progress import progress_reporting
from retarget.resources import sample_path
from retarget.summary import format_summary
from retarget.validation.verdict import Verdict
from retarget.warmup import warm_up_solver

from . import collector
from .main import add_command
from .options import (
    add_physics_options,
    add_reader_options,
    add_run_options,
    physics_output_path,
    run_options_from_args,
)

DESCRIPTION = """\
Retarget CLIP (BVH or MCAP; default: the bundled CMU sample) onto a MuJoCo model (default: the
bundled humanoid). The output format follows each -o file's extension (.npz, .bvh, .mcap);
-o may be repeated. Without -o the result goes to <clip>_<target>.npz in the current folder."""


def _warm_up() -> None:
    """The `before_solve` hook: compile the solver, saying so on stderr when it really compiles."""
    warm_up_solver(sys.stderr)
    collector.warmed_up()


def register(subparsers) -> None:
    parser = add_command(subparsers, "run", help="retarget a clip onto a MuJoCo model", description=DESCRIPTION)
    parser.add_argument("clip", nargs="?", default=str(sample_path()), metavar="CLIP", help="clip file (.bvh, .mcap)")
    parser.add_argument(
        "-o",
        "--output",
        action="append",
        type=Path,
        default=None,
        metavar="OUT",
        help="output file (.npz, .bvh, .mcap); repeat for several",
    )
    add_reader_options(parser)
    add_run_options(parser)
    add_physics_options(parser)
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.set_defaults(handler=run)


def default_output(clip: Path, target: Path) -> Path:
    return Path(f"{clip.stem}_{target.stem}.npz")


def run(args) -> int:
    inputs = [args.clip, args.target] + ([args.map] if args.map else [])
    physics_path = physics_output_path(args.physics_output)
    outputs = check_output_paths(
        (args.output or [default_output(Path(args.clip), Path(args.target))])
        + ([physics_path] if physics_path is not None else []),
        inputs,
    )
    if physics_path is not None:
        outputs = outputs[:-1]  # checked with the others; written by the rollout
    checks = ValidateOptions(validate=args.validate, assist=args.assist, physics_output=physics_path)
    writing = WriteOptions(mcap_encoding=args.mcap_encoding, mcap_source=args.mcap_source, fps=args.fps)
    # The solver is compiled once the inputs are known good, outside the summary's "solved in" figure.
    done = run_validate_write(
        args.clip,
        run_options_from_args(args),
        outputs,
        checks,
        writing,
        before_solve=_warm_up,
        progress=lambda: progress_reporting(sys.stderr, args.json, "retarget run"),
    )
    if args.json:
        print(json.dumps(done.to_dict()))
    else:
        print(format_summary(done.summary, [str(p) for p in done.written]))
        if done.validation is not None:
            print(f"validation: {format_verdict(done.validation)}")
    return 1 if args.validate and done.verdict != Verdict.PASS else 0


def format_verdict(validation: dict) -> str:
    """The verdict, the failed checks or the reason it could not run."""
    failed = validation.get("failed")
    return (
        validation["verdict"]
        + (f" ({', '.join(failed)})" if failed else "")
        + (f" ({validation['error']})" if "error" in validation else "")
    )
