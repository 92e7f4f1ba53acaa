"""`retarget map CLIP -o my_map.toml`: write a clip's complete inferred joint map to edit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from retarget import jointmap
from retarget.atomic import atomic_write_text
from retarget.errors import JointMapError, RetargetError
from retarget.io import load_clip
from retarget.mjcf import compile_mjcf
from retarget.resources import skeleton_path, skeletons_dir
from retarget.roles.mapwrite import render_map

from .main import add_command
from .options import add_unit_options

DESCRIPTION = """\
Write CLIP's complete joint map as TOML: every source role with the joint inferred for it (from
the tree, the first pose and the names), what it was inferred from and the other joints of its
chain as comments, and the target model's roles, effectors and solver hints. Edit it and pass
it with --map FILE; a map only needs the lines that differ from the inference.
With --bundled NAME, print one of the bundled naming conventions instead. Without -o the map
goes to stdout."""


def register(subparsers) -> None:
    parser = add_command(
        subparsers, "map", help="write a clip's inferred joint map as a TOML file to edit", description=DESCRIPTION
    )
    parser.add_argument("clip", nargs="?", default=None, metavar="CLIP", help="clip file (.bvh, .mcap)")
    parser.add_argument(
        "--target",
        type=Path,
        default=skeleton_path(),
        metavar="MJCF",
        help="target MuJoCo model whose roles go in [target]",
    )
    add_unit_options(parser)
    parser.add_argument(
        "--bundled",
        default=None,
        metavar="NAME",
        help="print the bundled map NAME ("
        + ", ".join(c.name for c in jointmap.builtin_conventions())
        + ") instead of inferring one",
    )
    parser.add_argument("-o", "--output", type=Path, default=None, metavar="OUT", help="TOML file to write")
    parser.set_defaults(handler=run)


def bundled_text(name: str) -> str:
    for convention in jointmap.builtin_conventions():
        if convention.name == name:
            return Path(convention.path).read_text(encoding="utf-8")
    raise JointMapError(
        f"no bundled map {name!r}; bundled maps: {', '.join(c.name for c in jointmap.builtin_conventions())}"
    )


def inferred_text(clip_path: str, target: Path, scale, up, name: str) -> tuple[str, list[str]]:
    """(TOML text, notes for stderr) of the clip's complete map."""
    reader = {k: v for k, v in (("scale", scale), ("up", up)) if v is not None}
    clip = load_clip(clip_path, **reader)
    names = list(clip.skeleton.names)
    notes: list[str] = []
    try:
        inferred = jointmap.infer_source_map(clip.motion)
        roles = inferred.roles
        evidence = {role: guess.evidence for role, guess in inferred.guesses.items()}
        alternatives = {role: guess.alternatives for role, guess in inferred.guesses.items()}
        unsure, warnings = inferred.unsure, inferred.warnings
    except JointMapError as exc:
        notes.append(f"{exc}; the map lists candidates by name to fill in")
        roles, evidence, alternatives, unsure, warnings = {}, {}, {}, (), ()
    missing = {role: jointmap.role_candidates(role, names) for role in jointmap.ROLES if role not in roles}
    target_map = jointmap.load_target_map(compile_mjcf(target))
    text = render_map(
        name,
        f"roles of {Path(clip_path).name}, inferred by retarget map",
        roles,
        evidence,
        alternatives,
        unsure,
        warnings,
        jointmap.ROLES,
        missing,
        target_map,
        str(skeletons_dir() / "maps" / "cmu.toml"),
    )
    return text, notes + list(warnings)


def run(args: argparse.Namespace) -> int:
    if args.output is not None:
        if args.output.is_dir():
            raise RetargetError(f"{args.output}: is a folder; -o needs a .toml file name")
        if args.output.suffix.lower() != ".toml":
            raise RetargetError(f"{args.output}: a map is a .toml file, got {args.output.suffix or 'no extension'!r}")
        if args.clip is not None and Path(args.clip).resolve() == args.output.resolve():
            raise RetargetError(f"{args.output}: the output would overwrite the clip")
    notes: list[str] = []
    if args.bundled is not None:
        text = bundled_text(args.bundled)
    elif args.clip is None:
        raise RetargetError("give a CLIP to infer its map, or --bundled NAME to print a bundled one")
    else:
        name = args.output.stem if args.output else Path(args.clip).stem
        text, notes = inferred_text(args.clip, args.target, args.scale, args.up, name)
    for note in notes:
        print(f"retarget map: {note}", file=sys.stderr)
    if args.output is None:
        sys.stdout.write(text)
    else:
        atomic_write_text(args.output, text)
        print(f"wrote {args.output}", file=sys.stderr)
    return 0
