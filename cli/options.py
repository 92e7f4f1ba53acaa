"""Options shared by several subcommands (reading clips, joint maps, targets, run settings)."""

from __future__ import annotations

import argparse
from pathlib import Path

from retarget.ik import Bounce, Order, PriorityMode, SolverOptions
from retarget.mjcf import UP_AXES
from retarget.options import PRIORITY_GROUPS, RunOptions
from retarget.resources import skeleton_path

MCAP_ENCODINGS = ("protobuf", "json")  # retarget.io.mcap_write.McapEncoding, without importing the writer


def auto_or(convert):
    """argparse type: the word 'auto' means None (detect), anything else goes through `convert`."""

    def parse(text: str):
        return None if text.lower() == "auto" else convert(text)

    parse.__name__ = convert.__name__
    return parse


def add_unit_options(parser: argparse.ArgumentParser) -> None:
    """How a clip file is read: its length unit and up axis."""
    parser.add_argument(
        "--scale",
        type=auto_or(float),
        default="auto",
        metavar="S",
        help="metres per file length unit, or 'auto' to detect it from the standing height",
    )
    parser.add_argument(
        "--up",
        type=auto_or(str.upper),
        default="auto",
        choices=("Y", "Z", None),
        metavar="{Y,Z,auto}",
        help="the file's up axis, or 'auto' to detect it",
    )


def add_reader_options(parser: argparse.ArgumentParser) -> None:
    """How a clip is read (`add_unit_options`) and which joint map it takes."""
    add_unit_options(parser)
    parser.add_argument(
        "--map",
        type=Path,
        default=None,
        metavar="FILE",
        help="joint map TOML instead of picking one from the joint names",
    )


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Options of `run` and `batch`: target, solver, priorities, outputs."""
    defaults = RunOptions()
    solver = defaults.solver
    parser.add_argument("--target", type=Path, default=skeleton_path(), metavar="MJCF", help="target MuJoCo model")
    parser.add_argument(
        "--target-up",
        type=auto_or(str.upper),
        default="auto",
        choices=UP_AXES + (None,),
        metavar="{+X,-X,+Y,-Y,+Z,-Z,auto}",
        help="the target rest pose's up axis, or 'auto' to detect it (the motion is placed upright)",
    )
    parser.add_argument(
        "--fps",
        type=float,
        default=None,
        metavar="N",
        help="resample the .csv and .tracking.npz outputs to N frames per second (slerp for rotations)",
    )
    parser.add_argument(
        "--topic", default=None, help="MCAP input: the FrameTransforms topic (None: the one with the most messages)"
    )
    parser.add_argument(
        "--priorities",
        default=",".join(defaults.priorities),
        help=f"effector groups, most important first ({', '.join(PRIORITY_GROUPS)})",
    )
    parser.add_argument(
        "--no-reroot", action="store_true", help="keep the pelvis as the base in every frame (no support-foot planting)"
    )
    parser.add_argument(
        "--no-flat-feet",
        action="store_true",
        help="planted feet keep the transferred orientation instead of resting sole-flat "
        "(for models whose ankles cannot roll, e.g. Unitree H1, humanoid_CMU)",
    )
    parser.add_argument("--no-reach-windows", action="store_true", help="ignore the target's reach windows")
    parser.add_argument("--no-comfort", action="store_true", help="ignore the target's comfort regions")
    parser.add_argument(
        "--balance",
        action="store_true",
        help="keep the centre of mass over the support polygon in stance (moves the pelvis)",
    )
    parser.add_argument(
        "--smooth-pelvis",
        action="store_true",
        help="hold the pelvis on a smooth path the legs can reach (no jitter where the source has "
        "none; for physics tracking and robots; about 1.6x the run time)",
    )
    parser.add_argument(
        "--roll-plants",
        action="store_true",
        help="planted feet roll over the toe at push-off and the heel at heel strike, as the source's do",
    )
    parser.add_argument(
        "--dynamic-balance",
        action="store_true",
        help="keep the zero-moment point (cart-table model) over the planted feet: a smooth "
        "horizontal shift of the pelvis over the whole clip",
    )
    parser.add_argument("--sweeps", type=int, default=solver.max_sweeps, help="CCD sweeps per frame")
    parser.add_argument("--order", choices=[o.value for o in Order], default=solver.order.value, help="CCD joint order")
    parser.add_argument(
        "--bounce",
        choices=[b.value for b in Bounce],
        default=solver.bounce.value,
        help="bounce strategy (paper 5.1-5.2)",
    )
    parser.add_argument(
        "--priority-mode",
        choices=[p.value for p in PriorityMode],
        default=solver.priority_mode.value,
        help="ordered or equal effector priorities",
    )
    parser.add_argument(
        "--mcap-encoding", choices=MCAP_ENCODINGS, default=MCAP_ENCODINGS[0], help="message encoding of .mcap outputs"
    )
    parser.add_argument(
        "--mcap-source",
        action="store_true",
        help="also write the scaled source skeleton on /source/tf in .mcap outputs",
    )
    parser.add_argument(
        "--validate",
        action="store_true",
        help="validate the result physically (see `retarget validate`); exit 1 if it fails",
    )


def run_options_from_args(args: argparse.Namespace) -> RunOptions:
    base = RunOptions()
    solver = SolverOptions(
        **{
            **base.solver.__dict__,
            "max_sweeps": args.sweeps,
            "order": args.order,
            "bounce": args.bounce,
            "priority_mode": args.priority_mode,
        }
    )
    return RunOptions(
        target=str(args.target),
        map_path=str(args.map) if args.map else None,
        scale=args.scale,
        up=args.up,
        target_up=getattr(args, "target_up", None),
        topic=args.topic,
        priorities=tuple(p.strip() for p in args.priorities.split(",") if p.strip()),
        reroot=not args.no_reroot,
        reach_windows=not args.no_reach_windows,
        comfort_regions=not args.no_comfort,
        balance=args.balance,
        smooth_pelvis=getattr(args, "smooth_pelvis", False),
        roll_planted_feet=getattr(args, "roll_plants", False),
        dynamic_balance=args.dynamic_balance,
        flat_feet=not getattr(args, "no_flat_feet", False),
        solver=solver,
    )


def add_physics_options(parser: argparse.ArgumentParser) -> None:
    """Options of the stepping check shared by `validate` and `run`."""
    parser.add_argument(
        "--physics-output",
        type=Path,
        default=None,
        metavar="OUT.npz",
        help="write the motion the physics rollout produced (the tracker's simulation) as a result file (.npz)",
    )
    parser.add_argument(
        "--assist",
        action="store_true",
        help="let the rollout help the root with a penalised residual wrench and report "
        "the help needed (rollout.assist)",
    )


def physics_output_path(path: Path | None) -> Path | None:
    """The --physics-output path, checked before any work (a .npz file name)."""
    from retarget.errors import RetargetError

    if path is not None and path.suffix.lower() != ".npz":
        raise RetargetError(f"--physics-output: expected a .npz file name, got {str(path)!r}")
    return path
