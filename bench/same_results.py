"""Whether `retarget run` gives the same result here as at a baseline ref, clip by clip.

    .venv/bin/python bench/same_results.py [CLIP ...] [--baseline-ref main] [--run-args '--target X.xml']
                                           [--keep DIR [--reuse-baseline]]

Runs `retarget run CLIP -o X.npz` in this checkout and in the baseline (unpacked with `git
archive`, as bench_batch_short.py does; its numba cache is kept there) and compares every
array of the two result files (largest |difference| of the numeric ones, in the arrays' units:
rad and m for qpos; names and the info JSON but its timings must be equal) and lists the
summary entries that differ (every number of `info_json["summary"]` but the timings). Default clips: the
bundled sample and three shared BVH clips (bandai, lafan, rokoko) when ../shared/mocap is there.
Exit status 1 when an array differs by more than --tolerance or a summary figure differs.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_batch_short import REPO, checkout, env_for  # noqa: E402

SHARED_CLIPS = ("bandai_walk_6ch.bvh", "lafan_names_metres_momask_template.bvh", "rokoko_video_dance_jesse.bvh")
#: Summary keys that measure the run's own time, not its result.
TIMING_KEYS = {"time_s", "frames_per_s"}


def default_clips() -> list[str]:
    clips = [""]  # the bundled sample
    shared = REPO.parent / "shared" / "mocap" / "bvh"
    for base in (shared, REPO.parent.parent / "shared" / "mocap" / "bvh"):
        if base.is_dir():
            clips += [str(base / name) for name in SHARED_CLIPS if (base / name).exists()]
            break
    return clips


def run(root: Path, clip: str, out: Path, extra: list[str]) -> None:
    # What the console script runs: `entry` where the checkout has it (the command's own process,
    # retarget_cli/collector.py), else `main`.
    command = "import sys; import retarget_cli.main as m; sys.exit(getattr(m, 'entry', m.main)())"
    cmd = [sys.executable, "-c", command, "run"]
    cmd += ([clip] if clip else []) + ["-o", str(out)] + extra
    done = subprocess.run(cmd, capture_output=True, text=True, env=env_for(root), cwd=root)
    if done.returncode != 0:
        raise SystemExit(f"retarget run failed in {root}: {done.stderr[-2000:]}")


def numbers(tree, path: str = "") -> dict[str, float]:
    """Every number of a JSON tree by its path, timing figures left out."""
    if isinstance(tree, dict):
        out: dict[str, float] = {}
        for key, value in tree.items():
            if key in TIMING_KEYS:
                continue
            out.update(numbers(value, f"{path}.{key}"))
        return out
    if isinstance(tree, list):
        out = {}
        for i, value in enumerate(tree):
            out.update(numbers(value, f"{path}[{i}]"))
        return out
    if isinstance(tree, bool) or tree is None or isinstance(tree, str):
        return {path: tree}  # type: ignore[dict-item]
    return {path: float(tree)}


def without_timings(tree):
    """A JSON tree without the entries that time the run."""
    if isinstance(tree, dict):
        return {k: without_timings(v) for k, v in tree.items() if k not in TIMING_KEYS}
    if isinstance(tree, list):
        return [without_timings(v) for v in tree]
    return tree


def compare(this: Path, base: Path, roots: tuple[Path, Path] = (REPO, REPO)) -> tuple[float, str, list[str]]:
    """(largest |difference| over the numeric arrays, its array, summary entries that differ);
    roots: the two checkouts, whose paths (the bundled files') are the same file."""
    a, b = np.load(this), np.load(base)

    def text(array, root: Path) -> str:  # either checkout's path is "<checkout>" in both files
        del root
        return str(array).replace(str(roots[0]), "<checkout>").replace(str(roots[1]), "<checkout>")

    worst, where = 0.0, ""
    for key in sorted(set(a.files) | set(b.files)):
        if key not in a.files or key not in b.files:
            return float("inf"), f"{key} only in one file", []
        x, y = a[key], b[key]
        if x.dtype.kind in "fiub" and y.dtype.kind in "fiub":
            if x.shape != y.shape:
                return float("inf"), f"{key} shape {x.shape} vs {y.shape}", []
            diff = float(np.max(np.abs(x.astype(float) - y.astype(float)), initial=0.0))
            if not np.array_equal(np.isnan(x.astype(float)), np.isnan(y.astype(float))):
                diff = float("inf")
            elif np.isnan(diff):
                diff = float(np.nanmax(np.abs(x.astype(float) - y.astype(float)), initial=0.0))
            if diff > worst:
                worst, where = diff, key
        elif key == "info_json":
            if without_timings(json.loads(text(x, roots[0]))) != without_timings(json.loads(text(y, roots[1]))):
                return float("inf"), "info_json (not the timings)", []
        elif x.shape != y.shape or any(text(u, roots[0]) != text(v, roots[1]) for u, v in zip(x.ravel(), y.ravel())):
            return float("inf"), key, []
    sa = numbers(json.loads(str(a["info_json"])).get("summary", {}))
    sb = numbers(json.loads(str(b["info_json"])).get("summary", {}))
    differing = [k for k in sorted(set(sa) | set(sb)) if sa.get(k) != sb.get(k)]
    return worst, where, differing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("clips", nargs="*", help="clip files (default: the bundled sample and three shared clips)")
    parser.add_argument("--baseline-ref", default="main")
    parser.add_argument(
        "--run-args", default="", help="more words for `retarget run`, e.g. '--target g1.xml' (split as a shell does)"
    )
    parser.add_argument("--tolerance", type=float, default=1e-9, help="largest |difference| allowed [rad, m]")
    parser.add_argument("--keep", type=Path, default=None, help="folder to keep the result files in")
    parser.add_argument(
        "--reuse-baseline", action="store_true", help="with --keep: reuse the baseline's result files found there"
    )
    args = parser.parse_args()
    clips = [str(Path(c).resolve()) for c in args.clips] or default_clips()
    base_root = checkout(args.baseline_ref)
    extra = shlex.split(args.run_args)
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for i, clip in enumerate(clips):
            name = Path(clip).stem if clip else "bundled_sample"
            this, base = folder / f"{i}_{name}_this.npz", folder / f"{i}_{name}_base.npz"
            run(REPO, clip, this, extra)
            if not (args.reuse_baseline and base.exists()):
                run(base_root, clip, base, extra)
            worst, where, differing = compare(this, base, (REPO, base_root))
            ok = worst <= args.tolerance and not differing
            failed |= not ok
            print(f"{name:45s} max |diff| {worst:.3g} ({where or '-'}); summary entries differing: {len(differing)}")
            for key in differing[:10]:
                print(f"    {key}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
