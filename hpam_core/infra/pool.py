"""Worker processes for the parallel sweeps (table builds, the paper's figure maps).

A plain ``ProcessPoolExecutor`` leaves workers behind in two cases: Ctrl-C reaches the whole
process group, so every worker prints its own ``KeyboardInterrupt`` traceback while the parent
waits for their tasks; and after ``kill -9`` of the parent the workers block forever on a queue
nobody writes to. Workers made here ignore SIGINT (the parent alone handles it and stops them),
and die with their parent: ``PR_SET_PDEATHSIG`` on Linux, and on every platform a watchdog
thread that exits the worker once its parent's pid is gone (checked every
``PARENT_POLL_S`` seconds).
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor

PARENT_POLL_S = 0.5  # the watchdog's period: an orphaned worker lives at most this long
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def default_workers(n_tasks: int | None = None) -> int:
    """One worker per CPU, no more than ``n_tasks``."""
    n = os.cpu_count() or 1
    return max(1, min(n, n_tasks)) if n_tasks is not None else n


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(PARENT_POLL_S)


def _init_worker(parent_pid: int, pids=None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if pids is not None:  # tell the parent who we are (terminate() stops us by pid)
        pids.put(os.getpid())
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the line above
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def process_pool(max_workers: int | None = None) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` whose workers ignore SIGINT and die with this process.

    Prefer :func:`worker_pool`, which also stops the workers at once on an error or Ctrl-C."""
    if max_workers is not None and (isinstance(max_workers, bool) or int(max_workers) < 1):
        raise ValueError(f"max_workers must be an integer >= 1, got {max_workers!r}")
    ctx = multiprocessing.get_context()
    pids = ctx.SimpleQueue()  # each worker puts its pid here when it starts
    executor = ProcessPoolExecutor(max_workers=max_workers, mp_context=ctx,
                                   initializer=_init_worker, initargs=(os.getpid(), pids))
    executor.hpam_worker_pids = pids  # read by worker_pids()
    executor.hpam_pids_seen = []
    return executor


def worker_pids(executor: ProcessPoolExecutor) -> list[int]:
    """Pids of the workers :func:`process_pool`'s ``executor`` has started so far (each reports
    its own when it starts: no reach into the executor's private worker table)."""
    q = getattr(executor, "hpam_worker_pids", None)
    seen = getattr(executor, "hpam_pids_seen", [])
    while q is not None and not q.empty():
        seen.append(q.get())
    return list(seen)


def _alive_children() -> set[int]:
    # active_children() also reaps the children that have exited (public API)
    return {c.pid for c in multiprocessing.active_children()}


def terminate(executor: ProcessPoolExecutor) -> None:
    """Stop ``executor`` now: pending tasks cancelled, running workers killed (SIGTERM)."""
    if hasattr(executor, "terminate_workers"):  # Python >= 3.14: the executor's own
        executor.terminate_workers()
        return
    pids = worker_pids(executor)
    executor.shutdown(wait=False, cancel_futures=True)
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    deadline = time.monotonic() + 5.0
    while set(pids) & _alive_children() and time.monotonic() < deadline:
        time.sleep(0.01)


@contextlib.contextmanager
def worker_pool(max_workers: int | None = None) -> Iterator[ProcessPoolExecutor]:
    """``with worker_pool(n) as ex:`` a :func:`process_pool` that is shut down cleanly on
    success and terminated at once on any exception (Ctrl-C included)."""
    executor = process_pool(max_workers)
    try:
        yield executor
    except BaseException:
        terminate(executor)
        raise
    executor.shutdown(wait=True)
