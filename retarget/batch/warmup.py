"""Compile the solver once, in the batch process, before any worker starts.

numba compiles the CCD kernels on their first call (about 35-40 s) and caches them on disk.
On a cold cache every worker would compile them again, each on its own, at the same time;
compiled once here, the workers load the cache. The kernels' argument types do not depend on
the clip, the target model or the options, so any short clip compiles what every clip needs.
"""

from __future__ import annotations

import time

from ..ik import kernels_cached
from .job import error_message

#: Frames of the bundled sample retargeted to compile the kernels (a few steps of walking:
#: stance, swing and base switches, so every kernel the pipeline calls runs once).
WARMUP_FRAMES = 60


def compile_solver() -> None:
    """Retarget the first WARMUP_FRAMES frames of the bundled sample onto the bundled humanoid,
    which compiles (and caches) every kernel of the pipeline."""
    from ..io import load_clip
    from ..jointmap import load_target_map, resolve_source_map
    from ..mjcf import compile_mjcf, load_model
    from ..pipeline import RunOptions, retarget_motion
    from ..resources import sample_path, skeleton_path
    from ..skeleton import Motion

    clip = load_clip(sample_path())
    motion = clip.motion
    short = Motion(skeleton=motion.skeleton, fps=motion.fps, root_translation=motion.root_translation[:WARMUP_FRAMES],
                   local_rotations=motion.local_rotations[:WARMUP_FRAMES],
                   local_translations=None if motion.local_translations is None
                   else motion.local_translations[:WARMUP_FRAMES])
    target = skeleton_path()
    tree = compile_mjcf(target)
    retarget_motion(short, resolve_source_map(clip.skeleton.names, None), tree, load_target_map(tree, None),
                    load_model(target), RunOptions(), str(sample_path()))


def ensure_compiled(note=None) -> bool:
    """Compile the solver here when numba's cache lacks it, telling `note(text)` before and
    after. Returns whether it compiled. A failure is only noted: each worker then compiles on
    its own, as it would have without this step."""
    if kernels_cached():
        return False
    note = note or (lambda text: None)
    note("compiling the solver once for all workers (first run only, about 40 s)...")
    started = time.perf_counter()
    try:
        compile_solver()
    except Exception as exc:
        note(f"could not compile the solver ahead ({error_message(exc)}); each worker compiles it")
        return False
    note(f"solver compiled in {time.perf_counter() - started:.1f} s")
    return True
