"""A local pool of worker processes that survives the death of one of them.

Each worker has its own pipe and gets one clip at a time, so this process always knows which
clip runs where. When a worker dies (SIGKILL, the kernel's out-of-memory killer, a crash in a
native library), only its clip is affected: it is queued again once (at the end, when fewer
clips run beside it), and if its worker dies again it is reported as `worker process died`
with the signal. A fresh worker takes the dead one's place; the other workers never notice.

Workers end when this process dies, even by SIGKILL: on Linux the kernel kills them
(prctl(PR_SET_PDEATHSIG)); elsewhere a thread in each worker checks its parent pid once a
second (it can run only while the worker is not inside a compiled kernel). A worker waiting
for a clip also ends when its pipe closes.

Workers are started with "spawn" (numba and MuJoCo do not survive a fork after threads) and
ignore SIGINT (the terminal sends it to the whole process group): only this process reacts to
Ctrl-C, stops the workers and re-raises.
"""

from __future__ import annotations

import ctypes
import gc
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

from ..errors import RetargetError
from .job import ClipJob, error_message, failure_record

Work = Callable[[ClipJob], dict]
OnDone = Callable[[ClipJob, dict], None]

#: A clip whose worker died is run this many more times before it is reported.
RETRIES = 1
PARENT_POLL_S = 1.0
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
_STOP_WAIT_S = 5.0


def request_death_signal() -> bool:
    """Linux: ask the kernel to SIGKILL this process when its parent dies; whether it could."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def watch_parent(parent_pid: int) -> None:
    """End this process when `parent_pid` is no longer its parent (the portable fallback: a
    daemon thread polling os.getppid(); exits at once if the parent is already gone)."""
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="retarget-parent-watch", daemon=True).start()


def worker_main(conn: Connection, work: Work, parent_pid: int) -> None:
    """A worker's life: say ready, then run each (key, job) received until None or EOF."""
    # A worker is a spawned process of its own, and what importing the pipeline left (numpy,
    # scipy, numba, MuJoCo: some 140,000 objects) lives as long as it does: frozen, it is left
    # out of the collections during its clips and as it exits (each a walk of all of them,
    # about 60 ms; bench/README.md, "Start-up and exit").
    gc.freeze()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    request_death_signal()
    watch_parent(parent_pid)  # after the request: catches a parent that died before it
    conn.send(("ready", os.getpid()))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the parent went away
            return
        if task is None:
            return
        key, job = task
        try:
            record = work(job)
        except Exception as exc:  # `process_clip` reports its own errors; this is a safety net
            record = failure_record(job, error_message(exc))
        try:
            conn.send(("done", key, record))
        except (EOFError, OSError):
            return
        except Exception as exc:  # the record could not be pickled
            conn.send(
                ("done", key, failure_record(job, f"the clip's record could not be sent back: {error_message(exc)}"))
            )


def death_message(exitcode: int | None) -> str:
    """`worker process died (killed by SIGKILL)`, or the exit code when no signal killed it."""
    if exitcode is not None and exitcode < 0:
        try:
            how = f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            how = f"killed by signal {-exitcode}"
    else:
        how = f"exit code {exitcode}"
    return f"worker process died ({how})"


@dataclass
class _Worker:
    process: multiprocessing.process.BaseProcess
    conn: Connection
    ready: bool = False
    task: tuple[int, ClipJob] | None = None  # (key, job) it is running


class WorkerPool:
    """`size` workers running `work` on clips; see the module docstring."""

    def __init__(self, size: int, work: Work) -> None:
        self.size = max(1, size)
        self.work = work
        self.context = multiprocessing.get_context("spawn")
        self.workers: list[_Worker] = []
        self.started = False  # some worker got ready: the pool can work

    def _start_worker(self) -> _Worker:
        parent_conn, child_conn = self.context.Pipe(duplex=True)
        process = self.context.Process(
            target=worker_main, args=(child_conn, self.work, os.getpid()), name="retarget-batch-worker", daemon=True
        )
        process.start()
        child_conn.close()  # only the worker holds its end: its death closes the pipe
        worker = _Worker(process, parent_conn)
        self.workers.append(worker)
        return worker

    @staticmethod
    def _receive(worker: _Worker) -> list[tuple]:
        """Every message the worker has sent (none lost when it died right after sending)."""
        messages = []
        try:
            while worker.conn.poll():
                messages.append(worker.conn.recv())
        except (EOFError, OSError):  # it died: the pipe is closed
            pass
        except Exception:  # a message cut off by its death (unpickling fails)
            pass
        return messages

    def run(self, jobs: Sequence[ClipJob], on_done: OnDone) -> None:
        """Run `jobs` (in order; a retried clip goes last) and call `on_done(job, record)` here
        as each finishes."""
        queue = deque((key, job) for key, job in enumerate(jobs))
        attempts = [0] * len(jobs)
        try:
            while queue or any(w.task is not None for w in self.workers):
                idle = [w for w in self.workers if w.task is None]
                while len(self.workers) < self.size and len(queue) > len(idle):
                    idle.append(self._start_worker())
                for worker in idle[: len(queue)]:
                    worker.task = queue.popleft()
                    try:
                        worker.conn.send(worker.task)
                    except OSError:  # it just died: its sentinel says so below
                        pass
                busy = [w for w in self.workers if w.task is not None]
                # Idle workers' deaths count too (a worker killed while waiting costs no clip).
                ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in self.workers]))
                for worker in list(self.workers):
                    if worker.conn not in ready and worker.process.sentinel not in ready:
                        continue
                    for message in self._receive(worker):
                        if message[0] == "ready":
                            worker.ready = self.started = True
                        elif message[0] == "done" and worker.task is not None and message[1] == worker.task[0]:
                            key, job = worker.task
                            worker.task = None
                            on_done(job, message[2])
                    if worker.process.sentinel in ready or not worker.process.is_alive():
                        self._bury(worker, queue, attempts, on_done)
        except BaseException:
            self.stop()
            raise
        self.close()

    def _bury(self, worker: _Worker, queue: deque, attempts: list[int], on_done: OnDone) -> None:
        """A worker is gone: requeue or report its clip; the next round starts a new worker."""
        worker.process.join(_STOP_WAIT_S)
        worker.conn.close()
        self.workers.remove(worker)
        if not worker.ready and not self.started:
            raise RetargetError(f"a batch worker could not start: {death_message(worker.process.exitcode)}")
        if worker.task is None:
            return
        key, job = worker.task
        attempts[key] += 1
        if attempts[key] <= RETRIES:
            queue.append((key, job))
        else:
            on_done(
                job,
                failure_record(
                    job,
                    f"{death_message(worker.process.exitcode)} on each of {RETRIES + 1} "
                    "attempts (out of memory or a crash in a native library?)",
                ),
            )

    def close(self) -> None:
        """Let idle workers exit on their own."""
        for worker in self.workers:
            try:
                worker.conn.send(None)
            except OSError:
                pass
        self._reap()

    def _reap(self) -> None:
        """Wait for every worker to end (killing one that does not), then forget them."""
        for worker in self.workers:
            worker.process.join(_STOP_WAIT_S)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(_STOP_WAIT_S)
            worker.conn.close()
        self.workers.clear()

    def stop(self) -> None:
        """End every worker now (Ctrl-C, or an error in this process)."""
        for worker in self.workers:
            if worker.process.is_alive():
                worker.process.terminate()
        self._reap()


def run_pool(jobs: Sequence[ClipJob], workers: int, on_done: OnDone, work: Work) -> None:
    """Clips in up to `workers` spawned processes, fed in the caller's job order."""
    WorkerPool(min(workers, len(jobs)), work).run(jobs, on_done)
