"""`retarget validate RESULT`: is a retargeted motion physically plausible on its model?"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from retarget.atomic import atomic_write_text, check_distinct, check_writable
from retarget.deliver import write_physics_output
from retarget.errors import RetargetError
from retarget.progress import progress_reporting
from retarget.validation import load_config, load_result_file, to_json, validate_result

from .main import add_command
from .options import add_physics_options, physics_output_path

DESCRIPTION = """\
Check a result written by `retarget run` (.npz) on its target model: floor and self
penetration, feet floating or skating while planted, joint limits, body and joint speeds,
the external force the motion needs at the root after contact support, joint torques against
the actuators' limits, and a physics rollout: a whole-body controller tracking the motion under
the actuators' torque limits (share of the clip tracked, tracking errors, assistance needed).
Thresholds come from skeletons/validation.toml (or --config). Exit code 0 when every check
passes, 1 when one fails, 2 on bad input."""


def register(subparsers) -> None:
    parser = add_command(subparsers, "validate", help="check a result's physical plausibility", description=DESCRIPTION)
    parser.add_argument("result", metavar="RESULT", help="result file written by `retarget run` (.npz)")
    parser.add_argument(
        "--target",
        type=Path,
        default=None,
        metavar="MJCF",
        help="model to validate on instead of the one the result names (same nq)",
    )
    parser.add_argument(
        "--map",
        type=Path,
        default=None,
        metavar="FILE",
        help="joint map TOML whose [target] table the run used (the same --map as `run`)",
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="TOML",
        help="thresholds file (default: the bundled validation.toml)",
    )
    parser.add_argument("--json", action="store_true", help="print the JSON report instead of text")
    parser.add_argument(
        "-o", "--output", type=Path, default=None, metavar="JSON", help="write the JSON report to this file"
    )
    parser.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="PNG",
        help="write a figure (a .png path, or a folder for <RESULT stem>.png); needs matplotlib",
    )
    parser.add_argument("--no-rollout", action="store_true", help="skip the physics rollout")
    add_physics_options(parser)
    parser.set_defaults(handler=run)


def _plot_path(plot: Path, result: Path) -> Path:
    if plot.is_dir() or plot.suffix.lower() != ".png":
        return plot / f"{result.stem}.png"
    return plot


def run(args) -> int:
    config = load_config(args.config)
    physics_path = physics_output_path(args.physics_output)
    if args.assist:
        config = config.with_assist()
    if args.no_rollout:
        if physics_path is not None:
            raise RetargetError("--physics-output needs the physics rollout: drop --no-rollout")
        config = config.without_rollout()
    result_path = Path(args.result)
    outputs = [
        p
        for p in (args.output, None if args.plot is None else _plot_path(args.plot, result_path), physics_path)
        if p is not None
    ]
    for path in outputs:
        check_writable(path)
    inputs = [result_path] + [p for p in (args.target, args.config) if p is not None]
    check_distinct(outputs, inputs)
    result = load_result_file(result_path)
    if args.plot is not None:
        from retarget.validation.plot import require_matplotlib

        require_matplotlib()  # fail on a missing matplotlib before the work, not after
    with progress_reporting(sys.stderr, args.json, "retarget validate"):
        report, facts = validate_result(result, args.target, config, map_path=args.map)
    payload = to_json(report)
    payload["input"] = {"result": str(result_path), **facts}
    if args.output is not None:
        atomic_write_text(args.output, json.dumps(payload, indent=1) + "\n")
    if physics_path is not None:
        write_physics_output(physics_path, result, report, facts["target_model"])
    if args.plot is not None:
        from retarget.validation.plot import plot_report

        plot_report(report, _plot_path(args.plot, result_path), title=result_path.name)
    if args.json:
        json.dump(payload, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        print(f"{result_path.name}: {report.frames} frames at {report.fps:g} fps on {facts['target_model']}")
        for check in report.checks:
            mark = "skip" if check.skipped else ("pass" if check.passed else "FAIL")
            print(f"  {mark:4}  {check.name:18} {check.reason}")
        print(f"verdict: {report.verdict}")
    return 0 if report.passed else 1
