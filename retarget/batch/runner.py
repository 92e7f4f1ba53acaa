"""Running clip jobs: in this process, in a local process pool, or on a Dask cluster.

Each runner calls `on_done(job, record)` in this process as clips finish (in completion
order). Ctrl-C (KeyboardInterrupt) cancels the clips not started, stops the running ones and
re-raises; the caller then removes the staging folder, so only finished outputs remain.

Local workers are started with "spawn": numba and MuJoCo do not survive a fork after threads.
They ignore SIGINT (the terminal sends it to the whole process group), so only this process
reacts to Ctrl-C and tears the pool down in order.
"""

from __future__ import annotations

import multiprocessing
import signal
import sys
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

from ..errors import RetargetError
from . import job as job_module
from .job import ClipJob, Status, error_message

OnDone = Callable[[ClipJob, dict], None]
INSTALL_HINT = "pip install retarget[distributed]"


def failure_record(job: ClipJob, message: str) -> dict:
    return {"clip": job.name, "source": job.source, "status": Status.ERROR, "message": message}


def run_inline(jobs: Sequence[ClipJob], on_done: OnDone) -> None:
    """One clip after the other in this process (workers = 0: debugging, tests)."""
    for job in jobs:
        on_done(job, job_module.process_clip(job))


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_workers(executor: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the worker processes now."""
    terminate = getattr(executor, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    # Before 3.14 there is no public way; shutdown() forgets the processes, so take them first.
    processes = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
    # The executor's threads may still write to the dead workers' pipes; what they report
    # then (EBADF, "Exception ignored in ...") is the shutdown itself, not a fault to show.
    sys.unraisablehook = lambda _unraisable: None
    manager = getattr(executor, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5)


def _outcome(future: Future, job: ClipJob) -> dict:
    try:
        return future.result()
    except BrokenProcessPool as exc:
        return failure_record(job, f"worker process died (crash or out of memory): {exc}")
    except Exception as exc:  # the pickled record could not come back, etc.
        return failure_record(job, error_message(exc))


def run_pool(jobs: Sequence[ClipJob], workers: int, on_done: OnDone) -> None:
    """Clips in `workers` spawned processes, fed longest-first by the caller's job order."""
    executor = ProcessPoolExecutor(max_workers=max(1, min(workers, len(jobs))),
                                   mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_ignore_sigint)
    try:
        futures = {executor.submit(job_module.process_clip, job): job for job in jobs}
        for future in as_completed(futures):
            on_done(futures[future], _outcome(future, futures[future]))
    except BaseException:
        _stop_workers(executor)
        raise
    executor.shutdown(wait=True)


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
    finish, and then replaces its outputs atomically (the manifest does not list it, so the
    next run redoes it).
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
        run_pool(jobs, workers, on_done)
