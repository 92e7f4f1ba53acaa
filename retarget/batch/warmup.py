"""Compile the solver once, in the batch process, before any worker starts.

numba compiles the CCD kernels on their first call (about 35-40 s) and caches them on disk.
On a cold cache every worker would compile them again, each on its own, at the same time;
compiled once here, the workers load the cache. The kernels' argument types do not depend on
the clip, the target model or the options, so the warm-up problem of `retarget.warmup`
compiles what every clip needs (checked: a full run afterwards adds no cache entry).
"""

from __future__ import annotations

import time

from ..ik import kernels_cached
from .job import error_message


def compile_solver() -> None:
    """Compile (and cache) every kernel of the pipeline: `retarget.warmup.warm_up_solver`."""
    from ..warmup import warm_up_solver

    warm_up_solver(None)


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
