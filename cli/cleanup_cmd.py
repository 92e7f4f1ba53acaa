"""`retarget cleanup CLIP -o OUT.bvh`: plant a clip's feet on its own skeleton."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from retarget.atomic import check_distinct, check_writable
from retarget.cleanup import cleanup_file
from retarget.errors import OutputPathError
from retarget.progress import progress_reporting
from retarget.warmup import warm_up_solver

from . import collector
from .main import add_command
from .options import add_reader_options

DESCRIPTION = """\
Detect foot contacts in a BVH clip, plant the feet (each planted foot becomes the fixed base of
the solve for its whole contact phase), re-solve legs and pelvis on the clip's own skeleton and
write BVH with the same hierarchy, channel layout, units and up axis. The upper body keeps its
rotations. Prints foot skate before and after."""


def _warm_up() -> None:
    """The `before_solve` hook: compile the solver, saying so on stderr when it really compiles."""
    warm_up_solver(sys.stderr)
    collector.warmed_up()


def register(subparsers) -> None:
    parser = add_command(subparsers, "cleanup", help="remove foot slide from a BVH clip", description=DESCRIPTION)
    parser.add_argument("clip", metavar="CLIP", help="BVH clip")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.bvh", help="cleaned BVH")
    add_reader_options(parser)
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.set_defaults(handler=run)


def run(args) -> int:
    check_writable(args.output)
    if args.output.suffix.lower() != ".bvh":
        raise OutputPathError(args.output, f"cleanup writes BVH; expected a .bvh output, got {args.output.suffix!r}")
    check_distinct([args.output], [args.clip] + ([args.map] if args.map else []))
    with progress_reporting(sys.stderr, args.json, "retarget cleanup"):
        out = cleanup_file(
            args.clip,
            args.output,
            scale=args.scale,
            up=args.up,
            map_path=str(args.map) if args.map else None,
            before_solve=_warm_up,
        )
    if args.json:
        print(json.dumps(out.summary))
        return 0
    for side, skate in out.summary["cleanup"].items():
        print(
            f"{side} foot skate during contact: {skate['skate_before_cm_s']:.3f} cm/s -> "
            f"{skate['skate_after_cm_s']:.3f} cm/s"
        )
    print(f"wrote {args.output}")
    return 0
