"""Running clip jobs: in this process, in a local process pool, or on a Dask cluster.

Each runner calls `on_done(job, record)` in this process as clips finish (in completion
order). Ctrl-C (KeyboardInterrupt) cancels the clips not started, stops the running ones and
re-raises; the caller then removes the staging folder, so only finished outputs remain.
The local pool (`pool.WorkerPool`) survives the death of a worker and ends with this process.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence

from ..errors import RetargetError
from . import job as job_module
from .job import ClipJob, error_message, failure_record
from .pool import run_pool

OnDone = Callable[[ClipJob, dict], None]
INSTALL_HINT = "pip install retarget[distributed]"


def run_inline(jobs: Sequence[ClipJob], on_done: OnDone) -> None:
    """One clip after the other in this process (workers = 0: debugging, tests)."""
    for job in jobs:
        on_done(job, job_module.process_clip(job))


def _distributed():
    try:
        import distributed
    except ImportError as exc:
        raise RetargetError(f"--scheduler needs Dask distributed, which is not installed: {INSTALL_HINT}") from exc
    return distributed


def run_dask(jobs: Sequence[ClipJob], scheduler: str, on_done: OnDone, connect_timeout_s: float = 10.0) -> None:
    """Clips as tasks on the Dask cluster at `scheduler` (e.g. tcp://host:8786).

    Workers need retarget installed and must see the input and output paths (a shared file
    system). A Ctrl-C cancels the tasks; a task already running on a remote worker may still
    finish, but it only writes into its staging folder, which this process removes.
    """
    distributed = _distributed()
    try:
        client = distributed.Client(scheduler, timeout=connect_timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise RetargetError(f"cannot connect to the Dask scheduler {scheduler!r}: {error_message(exc)}") from exc
    futures = []
    try:
        by_key = {}
        run_id = uuid.uuid4().hex[:12]  # keys unique per run: a cluster may still hold older results
        for index, job in enumerate(jobs):
            future = client.submit(job_module.process_clip, job, pure=False, key=f"retarget-{run_id}-{index}")
            by_key[future.key] = job
            futures.append(future)
        for future in distributed.as_completed(futures, loop=client.loop):
            job = by_key[future.key]
            try:
                record = future.result()
            except Exception as exc:  # worker lost, task failed to deserialise, ...
                record = failure_record(job, error_message(exc))
            on_done(job, record)
    except BaseException:
        client.cancel(futures, force=True)
        raise
    finally:
        client.close()


def run_jobs(jobs: Sequence[ClipJob], on_done: OnDone, workers: int = 1, scheduler: str | None = None) -> None:
    """Dask when `scheduler` is given, else a pool of `workers` processes (0: this process)."""
    if not jobs:
        return
    if scheduler:
        run_dask(jobs, scheduler, on_done)
    elif workers == 0:
        run_inline(jobs, on_done)
    else:
        run_pool(jobs, workers, on_done, job_module.process_clip)
