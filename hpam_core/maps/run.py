"""Build a design map: evaluate many designs on an executor, resumable through the cache.

Designs are deduplicated by hash, looked up in the cache, and the rest are sent to the executor
in batches of ``batch`` designs with at most ``2 * workers`` batches in flight; each finished
batch is written to the cache at once. A map killed midway (Ctrl-C, a lost machine, ``kill``)
therefore loses at most the batches in flight, and the next run reuses everything written.

``engine="auto"`` (no executor, no scheduler) starts in this process: designs are solved here for
up to ``AUTO_PROBE_S`` seconds, which measures what one costs and how many CPUs the machine
leaves idle meanwhile (``/proc/stat``: this process keeps one busy; elsewhere the 1-minute load
average, which lags by a minute); the rest go to a process pool of ``k`` workers
(:func:`choose_engine`: ``k`` at most the CPUs found free, this process's included) only when
the time a pool saves, the rest's estimated time here x (1 - 1/k), exceeds ``POOL_GAIN_MARGIN``
x the pool's start and stop (``POOL_START_S``, measured); else they are solved here too. A small
map never pays for worker processes, a large one pays their start once, and a machine already
busy keeps the map here (a pool only queues behind the others). ``benchmarks/bench_maps.py
--engine-table`` measures auto against serial, the pool and Dask from 2 to 10,000 designs.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from pathlib import Path

from ..infra.executors import _check_workers, open_executor
from ..model.design import MuscleDesign
from .evaluate import MapSpec, evaluate_batch
from .store import DesignCache, DesignMap, provenance, rows_to_columns

IN_FLIGHT_PER_WORKER = 2  # batches queued per worker: keeps workers busy, bounds the loss on a kill
MAX_AUTO_BATCH = 8  # designs per task when chosen automatically (a task costs ~0.05-0.5 s/design)
TASKS_PER_WORKER = 16  # automatic batches leave at least this many tasks per worker (balance)
AUTO_PROBE_S = 0.5  # engine "auto": seconds of designs solved in this process first (timing)
# a pool of 2 opened, its workers' first results back, closed: 0.08-0.18 s at load 13 on 2 cores
# (median 0.12 s of 8; fork start: the workers inherit this process's imports); bench_maps.py
# --engine-table prints it as "pool start s"
POOL_START_S = 0.15
POOL_GAIN_MARGIN = 2.0  # the pool must save this many times its start (the estimate's noise)
FREE_CPU = 0.5  # a CPU idle for at least this fraction of the probe counts as free


def auto_batch(n_todo: int, workers: int) -> int:
    """Designs per task: as many as keep TASKS_PER_WORKER tasks per worker, 1..MAX_AUTO_BATCH
    (fewer round trips to a scheduler; at most 2 x workers x 8 designs lost on a kill)."""
    return max(1, min(MAX_AUTO_BATCH, n_todo // (TASKS_PER_WORKER * max(1, workers))))


def default_cache_dir() -> Path:
    """``<hpam cache dir>/maps`` (:func:`hpam_core.infra.cachedir.cache_dir`)."""
    from ..infra.cachedir import cache_dir

    return cache_dir() / "maps"


def build_map(
    designs: Sequence[MuscleDesign],
    spec: MapSpec | None = None,
    *,
    executor: Executor | None = None,
    engine: str = "auto",
    workers: int | None = None,
    scheduler: str | None = None,
    cache_dir=None,
    batch: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> DesignMap:
    """Evaluate ``designs`` (see :mod:`hpam_core.maps.evaluate`) and return the map.

    ``executor``: any ``concurrent.futures.Executor``; if None, one is opened only when some
    design is not cached: ``engine`` ``"auto"`` (this process, then a process pool if the rest
    is long enough: see the module docstring; Dask when ``scheduler`` is given), ``"dask"``,
    ``"process"`` or ``"serial"``, with ``workers`` processes, or a running Dask cluster at
    ``scheduler`` (see :func:`hpam_core.infra.executors.open_executor`).
    ``batch``: designs per task (None: :func:`auto_batch`). ``cache_dir``: where per-design
    results are kept (default :func:`default_cache_dir`;
    ``False`` for no cache). ``progress(done, total)`` is called as designs complete (cached
    ones count as done at the start).
    """
    spec = MapSpec() if spec is None else spec
    if not isinstance(spec, MapSpec):
        raise ValueError(f"spec must be a MapSpec, got {type(spec).__name__}")
    designs = list(designs)
    if not designs:
        raise ValueError("designs must not be empty")
    for i, d in enumerate(designs):
        if not isinstance(d, MuscleDesign):
            raise ValueError(f"designs[{i}] must be a MuscleDesign, got {type(d).__name__}")
    if batch is not None and (isinstance(batch, bool) or int(batch) != batch or int(batch) < 1):
        raise ValueError(f"batch must be an integer >= 1 (or None: automatic), got {batch!r}")
    t0 = time.perf_counter()
    cache = None if cache_dir is False else DesignCache(
        default_cache_dir() if cache_dir is None else cache_dir, spec)
    hashes = [d.design_hash() for d in designs]
    unique: dict[str, MuscleDesign] = dict(zip(hashes, designs))
    records: dict[str, dict] = {}
    if cache is not None:
        for h in unique:
            rec = cache.get(h)
            if rec is not None:
                records[h] = rec
    cached = len(records)
    todo = [d for h, d in unique.items() if h not in records]
    total = len(unique)
    if progress is not None:
        progress(cached, total)
    engine_used, n_workers = "none", 0
    if todo and executor is None and engine == "auto" and scheduler is None:
        n_workers = _check_workers(workers)
        here, seconds, free = _probe(todo, spec, cache, records, progress, total)
        todo = todo[here:]
        engine, n_workers = choose_engine(seconds / here, len(todo), n_workers, free)
        workers = n_workers
        engine_used = "serial"
    if todo:
        with contextlib.ExitStack() as stack:
            if executor is None:
                executor = stack.enter_context(
                    open_executor(engine, workers=workers, scheduler=scheduler))
            name = getattr(executor, "engine", type(executor).__name__)
            engine_used = name if engine_used in ("none", name) else f"{engine_used}+{name}"
            n_workers = int(getattr(executor, "workers", getattr(executor, "_max_workers", 1)))
            batch = auto_batch(len(todo), n_workers) if batch is None else int(batch)
            _run(executor, todo, spec, batch, IN_FLIGHT_PER_WORKER * max(1, n_workers), cache,
                 records, progress, total)
    ordered = [records[h] for h in hashes if h in records]
    # a design listed twice appears once (its first position)
    seen: set[str] = set()
    uniq_records = []
    for rec in ordered:
        if rec["design_hash"] not in seen:
            seen.add(rec["design_hash"])
            uniq_records.append(rec)
    meta = provenance(spec, n_designs=total, evaluated=total - cached, cached=cached,
                      engine=engine_used, workers=n_workers, batch=batch,
                      solves=int(sum(r["solves"] for r in uniq_records)),
                      seconds=time.perf_counter() - t0)
    return DesignMap(columns=rows_to_columns(uniq_records), meta=meta)


def choose_engine(per_design_s: float, n_rest: int, workers: int,
                  free_cpus: float) -> tuple[str, int]:
    """``("process", k)`` or ``("serial", 1)`` for ``n_rest`` designs of ``per_design_s`` each
    (measured here), given ``workers`` at most and ``free_cpus`` (CPUs free for this work, this
    process's included). A pool of ``k = min(workers, n_rest, floor(free_cpus))`` saves about
    ``n_rest * per_design_s * (1 - 1/k)`` and costs its start and stop: it is chosen only when
    the saving exceeds ``POOL_GAIN_MARGIN * POOL_START_S``."""
    k = max(1, min(int(workers), int(n_rest), math.floor(free_cpus + 1e-9)))
    if k > 1 and n_rest * per_design_s * (1.0 - 1.0 / k) > POOL_GAIN_MARGIN * POOL_START_S:
        return "process", k
    return "serial", 1


def _idle_cpu_s() -> float | None:
    """CPU seconds this machine has been idle, all CPUs summed (``/proc/stat``: idle + iowait
    ticks); None where there is no /proc/stat."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return (int(fields[4]) + int(fields[5])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return None


def _free_cpus_by_load() -> float:
    """CPUs not kept busy by others by the 1-minute load average (this process, solving the
    probe, not counted; a fallback without /proc/stat: the average lags by a minute)."""
    n = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average on this platform: assume idle
        return float(n)
    return float(max(1.0, min(n, n - max(0.0, load - 1.0))))


def _store(recs, cache, records) -> None:
    for rec in recs:
        records[rec["design_hash"]] = rec
        if cache is not None:
            cache.put(rec)


def _probe(todo, spec, cache, records, progress, total) -> tuple[int, float, float]:
    """Solve designs of ``todo`` here, one at a time, for up to AUTO_PROBE_S seconds (at least
    one); returns how many, the seconds they took, and the CPUs free meanwhile (this process's
    one, plus those idle for at least FREE_CPU of the time; the load average without
    /proc/stat)."""
    idle0 = _idle_cpu_s()
    t0 = time.perf_counter()
    done = total - len(todo)
    n = 0
    while n < len(todo) and (n == 0 or time.perf_counter() - t0 < AUTO_PROBE_S):
        _store(evaluate_batch([todo[n]], spec), cache, records)
        n += 1
        if progress is not None:
            progress(done + n, total)
    seconds = time.perf_counter() - t0
    idle1 = _idle_cpu_s()
    if idle0 is None or idle1 is None or seconds <= 0.0:
        return n, seconds, _free_cpus_by_load()
    idle = max(0.0, idle1 - idle0) / seconds  # CPUs idle on average during the probe
    return n, seconds, 1.0 + math.floor(idle + (1.0 - FREE_CPU))


def _run(executor, todo, spec, batch, max_in_flight, cache, records, progress, total) -> None:
    batches = [todo[i:i + batch] for i in range(0, len(todo), batch)]
    pending: set = set()
    nxt = 0
    done = total - len(todo)
    try:
        while nxt < len(batches) or pending:
            while nxt < len(batches) and len(pending) < max_in_flight:
                pending.add(executor.submit(evaluate_batch, batches[nxt], spec))
                nxt += 1
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                recs = fut.result()
                _store(recs, cache, records)
                done += len(recs)
                if progress is not None:
                    progress(done, total)
    finally:
        for fut in pending:
            fut.cancel()


__all__ = ["build_map", "choose_engine", "default_cache_dir"]
