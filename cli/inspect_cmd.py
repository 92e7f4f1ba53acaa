"""`retarget inspect CLIP`: what a clip holds and how the tool will read it."""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from retarget import jointmap
from retarget.errors import JointMapError
from retarget.io import load_clip
from retarget.resources import sample_path
from retarget.units import standing_height_m

from .main import add_command
from .options import add_reader_options

DESCRIPTION = """\
Print a clip's frames, frame rate, duration, joints and End Sites, the hierarchy as a tree, the
channel layout, the units and up axis (detected unless given), the standing height in metres and
the role table: which joint takes each role (pelvis, left_knee ...), inferred from the tree, the
first pose and the names (amended by --map FILE), with the evidence and the roles it is unsure
of. `retarget map CLIP -o map.toml` writes that table as a map file to edit."""


TARGET_DESCRIPTION = """

Given a model (.xml MJCF or .urdf) instead: its degrees of freedom, height, mass, feet, the role
table inferred from it (amended by its sidecar and the [target] table of --map) with what each
role was inferred from, and the points head and hands are tracked at."""


def register(subparsers) -> None:
    parser = add_command(
        subparsers,
        "inspect",
        help="describe a BVH or MCAP clip, or a target model",
        description=DESCRIPTION + TARGET_DESCRIPTION,
    )
    parser.add_argument(
        "clip",
        nargs="?",
        default=str(sample_path()),
        metavar="CLIP|MODEL",
        help="clip file (.bvh, .mcap), or a target model (.xml MJCF, .urdf) to describe",
    )
    parser.add_argument(
        "--target-up",
        type=str.upper,
        default=None,
        choices=("+X", "-X", "+Y", "-Y", "+Z", "-Z"),
        help="MODEL: its rest pose's up axis (default: detected)",
    )
    add_reader_options(parser)
    parser.add_argument(
        "--topic", default=None, help="MCAP input: the FrameTransforms topic (None: the one with the most messages)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    parser.set_defaults(handler=run)


def matched_joint_map(joint_names: tuple[str, ...], map_path: Path | None) -> str | None:
    """Name of the joint map given by `map_path`, else of the bundled one the names fit (names only)."""
    if map_path is not None:
        return jointmap.resolve_source_map(joint_names, map_path).name
    found = jointmap.detect_source_map(joint_names)
    return None if found is None else found.name


def role_table(motion, map_path: Path | None) -> dict:
    """The clip's source map as JSON-ready data: name, roles with evidence, unsure roles, warnings.

    A clip whose roles cannot be inferred gets `"error"` (the message) instead of failing
    `inspect`; a bad --map file still fails.
    """
    try:
        found = jointmap.resolve_source_map(motion, map_path)
    except JointMapError as exc:
        if map_path is not None:
            raise
        return {"joint_map": None, "roles": {}, "unsure": [], "warnings": [], "error": str(exc)}
    return {
        "joint_map": found.name,
        "roles": {
            role: {"joint": joint, "evidence": found.evidence.get(role, ""), "sure": role not in found.unsure}
            for role, joint in found.roles.items()
        },
        "unsure": list(found.unsure),
        "warnings": list(found.warnings),
        "error": None,
    }


def _group_label(chans: tuple[str, ...]) -> str:
    if chans and all(c.endswith("rotation") for c in chans):
        return f"{len(chans)} {''.join(c[0] for c in chans)}"
    return f"{len(chans)} ({' '.join(chans)})"


def channel_layout(names, channels, end_site) -> str:
    """One line: the root's channels, then the other joints' (grouped when mixed)."""
    root = f"root: {len(channels[0])} ({' '.join(channels[0])})"
    others = [(n, c) for n, c, e in list(zip(names, channels, end_site))[1:] if not e]
    if not others:
        return root
    groups = Counter(c for _, c in others)
    if len(groups) == 1:
        return f"{root}; others: {_group_label(others[0][1])}"
    parts = []
    for k, (chans, count) in enumerate(groups.most_common()):
        who = [n for n, c in others if c == chans]
        listed = "" if k == 0 else " (" + ", ".join(who[:4]) + (", ..." if len(who) > 4 else "") + ")"
        parts.append(f"{count} x {_group_label(chans)}{listed}")
    return f"{root}; others mixed: " + ", ".join(parts)


def describe(clip, roles: dict) -> dict:
    """The JSON-ready summary of a loaded clip (`roles`: see `role_table`)."""
    skel, motion = clip.skeleton, clip.motion
    channels = getattr(clip, "channels", None)
    end_sites = int(skel.end_site.sum())
    return {
        "clip": str(clip.path),
        "frames": motion.num_frames,
        "fps": motion.fps,
        "duration_s": motion.duration_s,
        "joints": skel.num_joints - end_sites,
        "end_sites": end_sites,
        "height_m": round(standing_height_m(motion), 4),
        "units": getattr(clip, "units", "m"),
        "scale_m": getattr(clip, "scale_m", 1.0),
        "up_axis": getattr(clip, "up_axis", "Z"),
        "channel_layout": None if channels is None else channel_layout(skel.names, channels, skel.end_site),
        "joint_map": roles["joint_map"],
        "roles": roles["roles"],
        "unsure_roles": roles["unsure"],
        "role_warnings": roles["warnings"],
        "roles_error": roles["error"],
        "hierarchy": [
            {"name": name, "parent": None if p < 0 else skel.names[p], "end_site": bool(e)}
            for name, p, e in zip(skel.names, skel.parents, skel.end_site)
        ],
    }


def hierarchy_tree(hierarchy: list[dict]) -> list[str]:
    depth: dict[str, int] = {}
    lines = []
    for joint in hierarchy:
        depth[joint["name"]] = 0 if joint["parent"] is None else depth[joint["parent"]] + 1
        suffix = "  (End Site)" if joint["end_site"] else ""
        lines.append("  " * (depth[joint["name"]] + 1) + joint["name"] + suffix)
    return lines


def format_text(info: dict, scale_given: bool, up_given: bool) -> str:
    units = f"{info['scale_m']:.6g} m per file unit"
    units += " (given)" if scale_given else f" = {info['units']} (detected)"
    up_how = "given" if up_given else "detected"
    lines = [
        f"clip       {info['clip']}",
        f"frames     {info['frames']} at {info['fps']:.6g} fps ({info['duration_s']:.3f} s)",
        f"joints     {info['joints']} (+{info['end_sites']} End Sites)",
        f"units      {units}",
        f"up axis    {info['up_axis']} ({up_how})",
        f"height     {info['height_m']:.3f} m (standing: highest minus lowest point, rest pose or first frame)",
    ]
    if info["channel_layout"] is not None:
        lines.append(f"channels   {info['channel_layout']}")
    lines.append(f"joint map  {info['joint_map'] or 'none: ' + info['roles_error']}")
    if info["roles"]:
        lines.append("roles      (role, joint, inferred from; ? = unsure)")
        width = max(len(role) for role in info["roles"])
        joint_width = max(len(r["joint"]) for r in info["roles"].values())
        for role, found in info["roles"].items():
            mark = " " if found["sure"] else "?"
            lines.append(f"  {mark} {role:<{width}}  {found['joint']:<{joint_width}}  {found['evidence']}")
    for warning in info["role_warnings"]:
        lines.append(f"warning    {warning}")
    lines.append("hierarchy")
    return "\n".join(lines + hierarchy_tree(info["hierarchy"]))


MODEL_SUFFIXES = (".xml", ".mjcf", ".urdf")


def run(args: argparse.Namespace) -> int:
    if Path(args.clip).suffix.lower() in MODEL_SUFFIXES:  # a target model, not a clip
        from retarget.roles.describe import describe_target, format_target

        info = describe_target(args.clip, getattr(args, "target_up", None), args.map)
        print(json.dumps(info) if args.json else format_target(info))
        return 0
    options = {key: value for key, value in (("scale", args.scale), ("up", args.up)) if value is not None}
    if args.topic is not None and Path(args.clip).suffix.lower() == ".mcap":  # as `run`: BVH has no topics
        options["topic"] = args.topic
    clip = load_clip(args.clip, **options)
    info = describe(clip, role_table(clip.motion, args.map))
    if args.json:
        print(json.dumps(info))
    else:
        print(format_text(info, scale_given=args.scale is not None, up_given=args.up is not None))
    return 0
