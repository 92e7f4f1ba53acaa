"""Throughput of `retarget batch` on the shared clips with 1 and 2 local workers.

    .venv/bin/python bench/bench_batch.py [--workers 1,2] [--clips '../shared/mocap/bvh/*.bvh']

Every clip counts (unmappable ones end as errors, quickly). Each run starts a fresh process
pool (spawn + imports + numba cache load are part of the wall time) and uses --force, so no
clip is skipped. Prints clips/s, frames/s and the scaling ratio against the first worker count,
and the longest single clip: with N workers a batch cannot take less than that clip, so a
library dominated by one long clip scales poorly whatever N. On a machine shared with other
jobs the ratio is noisy.
"""

from __future__ import annotations

import argparse
import glob
import os
import tempfile
import time
from pathlib import Path

from retarget.batch import BatchOptions, run_batch

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CLIPS = str(REPO.parent / "shared" / "mocap" / "bvh" / "*.bvh")


def measure(clips: list[str], workers: int, out_dir: Path) -> dict:
    started = time.perf_counter()
    report = run_batch(clips, BatchOptions(out_dir=out_dir, workers=workers, force=True))
    wall = time.perf_counter() - started
    done = [r for r in report.records if r["status"] in ("ok", "failed_validation")]
    frames = sum(r["frames"] for r in done)
    longest = max(done, key=lambda r: r["time_s"], default=None)
    return {
        "workers": workers,
        "wall_s": wall,
        "clips": len(report.records),
        "ok": len(done),
        "errors": len(report.records) - len(done),
        "frames": frames,
        "clips_per_s": len(report.records) / wall,
        "frames_per_s": frames / wall,
        "busy_s": sum(r["time_s"] for r in report.records),
        "longest": (longest["clip"], longest["time_s"]) if longest else ("", 0.0),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--clips", default=DEFAULT_CLIPS, help="glob of the clips")
    args = parser.parse_args()
    clips = sorted(glob.glob(args.clips))
    if not clips:
        raise SystemExit(f"no clip matches {args.clips} (is ../shared beside the checkout?)")
    counts = [int(w) for w in args.workers.split(",")]
    print(f"{len(clips)} clips from {args.clips}; {os.cpu_count()} cores")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for workers in counts:
            row = measure(clips, workers, Path(tmp) / f"w{workers}")
            rows.append(row)
            print(
                f"workers {workers}: {row['wall_s']:6.2f} s wall, {row['clips_per_s']:5.2f} clips/s, "
                f"{row['frames_per_s']:7.1f} frames/s ({row['ok']} ok, {row['errors']} errors, {row['frames']} "
                f"frames; clip time sum {row['busy_s']:.2f} s, longest {row['longest'][0]} {row['longest'][1]:.2f} s)"
            )
    base = rows[0]
    for row in rows[1:]:
        print(
            f"scaling {base['workers']} -> {row['workers']} workers: x{base['wall_s'] / row['wall_s']:.2f} "
            f"(bound by the longest clip: x{base['wall_s'] / max(row['longest'][1], 1e-9):.2f} at most)"
        )


if __name__ == "__main__":
    main()
