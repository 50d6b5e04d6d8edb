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


def _init_worker(parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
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
    return ProcessPoolExecutor(max_workers=max_workers, initializer=_init_worker,
                               initargs=(os.getpid(),))


def terminate(executor: ProcessPoolExecutor) -> None:
    """Stop ``executor`` now: pending tasks cancelled, running workers killed (SIGTERM)."""
    # Python < 3.14 has no public terminate_workers(): reach the worker table directly
    procs = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(timeout=5)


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
