"""Where many independent solves run: one ``concurrent.futures.Executor`` seam for the table build
and the design maps, with three engines behind it.

- ``"serial"``: in this process, one task after another (:class:`SerialExecutor`).
- ``"process"``: a local ``ProcessPoolExecutor`` (:func:`hpam_core.infra.pool.worker_pool`: its
  workers ignore Ctrl-C and die with their parent).
- ``"dask"``: ``dask.distributed`` (the optional extra, ``pip install '.[dask]'``): a
  ``LocalCluster`` of single-threaded worker processes on this machine (spawned with Ctrl-C
  ignored, which they inherit, so Ctrl-C stops this process alone and it shuts the cluster down,
  during the cluster's start too; Dask's nannies end them when this process dies), or a running cluster
  given by its scheduler address (``tcp://host:8786``). Tasks go through the client's
  ``concurrent.futures`` adapter (``Client.get_executor``), so callers see a plain Executor.
- ``"auto"`` (default): Dask only when a scheduler address is given (a cluster beyond this
  machine); on one machine the process pool (serial for one worker). A LocalCluster costs 2-5 s
  to start and a round trip per task through its scheduler, and on one machine it does the
  process pool's work: with ``auto`` it was the slowest engine at every map size (issue 25).
  ``hpam_core.maps.build_map`` refines ``auto`` further: serial for small work (see there).

Workers run single-threaded BLAS (the solver pins it itself), so ``workers`` is the number of
cores used. Every engine returns the same results: a task's output depends only on its inputs.

Security. A Dask worker runs whatever its scheduler sends it, so whoever can reach the scheduler
runs code as this user (``client.run``). The LocalCluster is therefore closed: its scheduler,
workers and client speak TLS with temporary credentials made for this run
(``distributed.security.Security.temporary()``: a fresh CA and key, in memory only; needs the
``cryptography`` package, in the ``dask`` extra), so another process on the host (another user,
or a program of this one) that connects to its loopback port is refused. Its dashboard (HTTP,
no code execution) also listens on loopback only. A running cluster given as ``scheduler`` is as
secure as it was started: secure it with TLS and certificates signed by your own CA (``dask
scheduler --tls-ca-file ca.pem --tls-cert sched.pem --tls-key sched.key``, the workers likewise,
with ``--tls-ca-file``/``--tls-cert``/``--tls-key`` of their own), and give this side its
certificate through Dask's configuration before running hpam::

    export DASK_DISTRIBUTED__COMM__TLS__CA_FILE=ca.pem
    export DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT=client.pem
    export DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY=client.key
    export DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION=True
    hpam map build ... --scheduler tls://host:8786

(``Client(scheduler)`` reads them; a ``tcp://`` scheduler is unauthenticated: anyone who can
reach its port runs code in its workers; keep it on a private network, or use TLS.)
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import threading
from collections.abc import Iterator
from concurrent.futures import Executor, Future

from .pool import worker_pool

ENGINES = ("auto", "serial", "process", "dask")

DASK_HINT = ("pip install '.[dask]' from a checkout (or pip install 'dask[distributed]' "
             "cryptography)")


class SerialExecutor(Executor):
    """Runs each submitted call at once, in this process; returns completed futures."""

    def __init__(self) -> None:
        self._max_workers = 1

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 (delivered through the future, as a pool does)
            fut.set_exception(exc)
        return fut


def dask_available() -> bool:
    """True when ``dask.distributed`` can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _check_workers(workers) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or int(workers) != workers or int(workers) < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    return int(workers)


def resolve_engine(engine: str = "auto", scheduler: str | None = None,
                   workers: int | None = None) -> str:
    """The engine ``open_executor`` would use: ``serial``, ``process`` or ``dask``.

    ``auto``: ``dask`` with a scheduler address, else ``process`` (``serial`` for one worker)."""
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {list(ENGINES)}, got {engine!r}")
    if scheduler is not None:
        if engine not in ("auto", "dask"):
            raise ValueError(f"a scheduler address needs engine 'dask' or 'auto', not {engine!r}")
        return "dask"
    if engine == "auto":
        return "serial" if _check_workers(workers) == 1 else "process"
    return engine


@contextlib.contextmanager
def _workers_born_ignoring_sigint() -> Iterator[None]:
    """Dask worker processes started inside are born with SIGINT ignored; this process keeps
    its own Ctrl-C all along (a KeyboardInterrupt wherever it lands, the cluster's start too).

    A terminal's Ctrl-C goes to the whole process group: without this every Dask worker prints
    its own KeyboardInterrupt traceback (about 60 lines for 2 workers) before the one-line
    message. An ignored signal stays ignored across fork and exec, but a signal's disposition is
    the whole process's: until issue 25 this process ignored SIGINT for the 2-5 s of the
    cluster's start, and a Ctrl-C meanwhile was lost (the build went on). Now the workers come
    from multiprocessing's fork server (Dask's ``multiprocessing-method: forkserver``, set here
    for the cluster's life), which this process starts with SIGINT ignored for the few
    milliseconds of its spawn: the server ignores Ctrl-C and the workers it forks inherit that.
    Signals are set from the main thread only; elsewhere, or without a fork server (Windows),
    the workers are spawned as Dask does by default (and print their tracebacks on a Ctrl-C)."""
    import dask

    if (threading.current_thread() is not threading.main_thread()
            or "forkserver" not in multiprocessing.get_all_start_methods()):
        yield
        return
    from multiprocessing import forkserver

    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        get_mp_context()  # Dask's fork server preloads (distributed and its dependencies)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            forkserver.ensure_running()  # inherits SIGINT ignored (a running one is kept)
        finally:
            signal.signal(signal.SIGINT, previous)
        yield


def _quiet_workers(client) -> None:
    """Every worker of ``client``'s LocalCluster, a restarted one too, logs at CRITICAL only
    (``silence_logs`` reaches the nannies' logger, not the workers' ``distributed.worker``)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class QuietLogs(WorkerPlugin):
        name = "hpam-quiet-logs"

        def setup(self, worker) -> None:
            logging.getLogger("distributed").setLevel(logging.CRITICAL)

    client.register_plugin(QuietLogs())


def _local_security():
    """Temporary TLS credentials for a LocalCluster (module docstring, Security)."""
    try:
        from distributed.security import Security

        return Security.temporary()
    except ImportError:  # Security.temporary needs cryptography
        raise ImportError("the local Dask cluster is secured with TLS, which needs the "
                          f"cryptography package: pip install cryptography ({DASK_HINT})"
                          ) from None


@contextlib.contextmanager
def open_executor(
    engine: str = "auto", *, workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """A context manager yielding an Executor (see the module docstring); shut down on exit.

    ``workers``: processes of a local pool or LocalCluster (default: the CPU count; ignored for a
    running cluster). ``scheduler``: address of a running Dask scheduler, e.g.
    ``tcp://127.0.0.1:8786``. The executor carries ``engine`` and ``workers`` attributes.
    """
    kind = resolve_engine(engine, scheduler, workers)
    n = _check_workers(workers)
    with contextlib.ExitStack() as stack:
        if kind == "serial":
            ex: Executor = SerialExecutor()
            n = 1
        elif kind == "process":  # workers ignore Ctrl-C and die with this process
            ex = stack.enter_context(worker_pool(n))
        else:
            try:
                from distributed import Client, LocalCluster
            except ImportError:
                raise ImportError(f"the Dask engine needs dask.distributed: {DASK_HINT}") from None
            if scheduler is not None:
                if not isinstance(scheduler, str) or "://" not in scheduler:
                    raise ValueError(
                        f"scheduler must be an address like tcp://host:8786, got {scheduler!r}")
                client = stack.enter_context(Client(scheduler, timeout="20s"))
                n = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
            else:  # scheduler and its HTTP endpoint on loopback, random ports
                # logs at CRITICAL only, the workers' too (_quiet_workers): on Ctrl-C the
                # scheduler can go down while a worker is mid-solve, and each missed heartbeat
                # then logged an ERROR with its traceback (about 60 lines) under the one-line
                # message. Task errors still reach the caller through the futures.
                security = _local_security()  # TLS: nobody else on the host gets in (docstring)
                stack.enter_context(_workers_born_ignoring_sigint())
                # the scheduler first, then the workers: a Ctrl-C while they start finds the
                # cluster on the stack, which closes it (out of a half-run constructor it was
                # closed at exit with tracebacks, by Dask's atexit hook)
                cluster = stack.enter_context(LocalCluster(
                    n_workers=0, threads_per_worker=1, processes=True, host="127.0.0.1",
                    dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
                    security=security, protocol="tls://"))
                cluster.scale(n)
                cluster.wait_for_workers(n)
                client = stack.enter_context(Client(cluster))
                _quiet_workers(client)
            ex = client.get_executor(pure=False)
            ex.client = client  # for callers that want the cluster (e.g. its workers' pids)
        ex.engine = kind
        ex.workers = n
        yield ex


__all__ = ["DASK_HINT", "ENGINES", "SerialExecutor", "dask_available", "open_executor",
           "resolve_engine"]
