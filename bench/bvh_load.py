"""Time `load_bvh` (and `save_bvh`) on a clip: `python bench/bvh_load.py [CLIP] [--repeat N]`.

Default clip: the bundled CMU walk (2 MB, 2752 frames x 96 channels). Prints the best of N
wall-clock times in milliseconds for the parse alone, the full load, and the save.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from retarget.io.bvh import load_bvh, save_bvh_clip
from retarget.io.bvh_read import read_bvh_raw
from retarget.resources import sample_path


def best_ms(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1000 * min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("clip", nargs="?", default=str(sample_path()))
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    clip = load_bvh(args.clip)
    size_mb = Path(args.clip).stat().st_size / 1e6
    print(f"{args.clip}: {size_mb:.2f} MB, {clip.motion.num_frames} frames, {sum(map(len, clip.channels))} channels")
    print(f"parse (text -> arrays): {best_ms(lambda: read_bvh_raw(args.clip), args.repeat):8.1f} ms")
    print(f"load_bvh (full):        {best_ms(lambda: load_bvh(args.clip), args.repeat):8.1f} ms")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.bvh"
        print(f"save_bvh_clip:          {best_ms(lambda: save_bvh_clip(out, clip), args.repeat):8.1f} ms")


if __name__ == "__main__":
    main()
