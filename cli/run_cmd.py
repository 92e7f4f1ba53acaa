"""`retarget run [CLIP]`: retarget a clip onto a MuJoCo model and write NPZ / BVH / MCAP."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from retarget.export import check_output_paths, write_outputs
from retarget.pipeline import retarget_clip
from retarget.progress import progress_reporting
from retarget.resources import sample_path
from retarget.summary import format_summary
from retarget.validation.verdict import Verdict
from retarget.warmup import warm_up_solver

from .main import add_command
from .options import (add_physics_options, add_reader_options, add_run_options, physics_output_path,
                      run_options_from_args)

DESCRIPTION = """\
Retarget CLIP (BVH or MCAP; default: the bundled CMU sample) onto a MuJoCo model (default: the
bundled humanoid). The output format follows each -o file's extension (.npz, .bvh, .mcap);
-o may be repeated. Without -o the result goes to <clip>_<target>.npz in the current folder."""


def _warm_up() -> None:
    """The `before_solve` hook: compile the solver, saying so on stderr when it really compiles."""
    warm_up_solver(sys.stderr)


def register(subparsers) -> None:
    parser = add_command(subparsers, "run", help="retarget a clip onto a MuJoCo model", description=DESCRIPTION)
    parser.add_argument("clip", nargs="?", default=str(sample_path()), metavar="CLIP", help="clip file (.bvh, .mcap)")
    parser.add_argument("-o", "--output", action="append", type=Path, default=None, metavar="OUT",
                        help="output file (.npz, .bvh, .mcap); repeat for several")
    add_reader_options(parser)
    add_run_options(parser)
    add_physics_options(parser)
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.set_defaults(handler=run)


def default_output(clip: Path, target: Path) -> Path:
    return Path(f"{clip.stem}_{target.stem}.npz")


def validation_payload(result, target, map_path=None, assist: bool = False, physics_output: Path | None = None):
    """(verdict dict, per-frame metrics) of `retarget validate` on a fresh result, with the run's
    map; a validation that cannot run gives the verdict "error" and its reason (the finished
    result is still written). With `physics_output`, the rollout's simulated motion is written
    there too."""
    from retarget.errors import RetargetError
    from retarget.validation import ValidationConfig, Verdict, per_frame_metrics, to_json, validate_result

    try:
        report, facts = validate_result(result, target, ValidationConfig().with_assist(assist), map_path=map_path)
    except RetargetError as exc:
        return {"verdict": Verdict.ERROR.value, "error": str(exc)}, None
    if physics_output is not None:
        from .validate_cmd import write_physics_output

        write_physics_output(physics_output, result, report, facts["target_model"])
    payload = to_json(report, per_frame=False)
    return payload, per_frame_metrics(report)


def run(args) -> int:
    options = run_options_from_args(args)
    inputs = [args.clip, args.target] + ([args.map] if args.map else [])
    physics_path = physics_output_path(args.physics_output)
    outputs = check_output_paths((args.output or [default_output(Path(args.clip), Path(args.target))])
                                 + ([physics_path] if physics_path is not None else []), inputs)
    if physics_path is not None:
        outputs = outputs[:-1]  # checked with the others; written by the rollout
    validating = args.validate or physics_path is not None or args.assist
    with progress_reporting(sys.stderr, args.json, "retarget run"):
        # Compiled once the inputs are known good, outside the summary's "solved in" figure.
        run_out = retarget_clip(args.clip, options, before_solve=_warm_up)
    summary = dict(run_out.summary)
    per_frame = None
    if validating:
        with progress_reporting(sys.stderr, args.json, "retarget run"):
            verdict, per_frame = validation_payload(run_out.result, args.target, args.map, args.assist, physics_path)
        summary["validation"] = verdict
    mcap = {"encoding": args.mcap_encoding, "include_source": args.mcap_source, "validation": per_frame}
    written = write_outputs(run_out.result, run_out.tree, outputs, mcap_options=mcap, fps=args.fps)
    summary["outputs"] = [str(p) for p in written]
    if physics_path is not None:
        summary["physics_output"] = str(physics_path)
    if args.json:
        print(json.dumps(summary))
    else:
        print(format_summary(summary, [str(p) for p in written]))
        if validating:
            print(f"validation: {summary['validation']['verdict']}"
                  + (f" ({', '.join(summary['validation'].get('failed', []))})"
                     if summary["validation"].get("failed") else "")
                  + (f" ({summary['validation']['error']})" if "error" in summary["validation"] else ""))
    if args.validate and summary["validation"]["verdict"] != Verdict.PASS:
        return 1
    return 0
