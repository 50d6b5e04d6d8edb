"""Build a design map: evaluate many designs on an executor, resumable through the cache.

Designs are deduplicated by hash, looked up in the cache, and the rest are sent to the executor
in batches of ``batch`` designs with at most ``2 * workers`` batches in flight; each finished
batch is written to the cache at once. A map killed midway (Ctrl-C, a lost machine, ``kill``)
therefore loses at most the batches in flight, and the next run reuses everything written.

``engine="auto"`` (no executor, no scheduler) starts in this process: designs are solved here for
up to ``AUTO_PROBE_S`` seconds, which times one design; the rest go to a process pool only when
they are estimated to take longer than ``AUTO_POOL_MIN_S`` here and more than one worker would
share them on a core of its own (the CPUs not busy by the 1-minute load average, this process
counted free: on a machine already loaded a pool only adds processes to the queue; measured at
load 4-6 on 2 cores, 400 designs: pool 42 designs/s against 50 serially), else they are solved
here too. A small map never pays for worker processes and a
large one pays their start (0.1-0.2 s) once: ``benchmarks/bench_maps.py`` measures it against
serial, the pool and Dask from 2 to 10,000 designs.
"""

from __future__ import annotations

import contextlib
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
AUTO_PROBE_S = 1.0  # engine "auto": seconds of designs solved in this process first (timing)
# engine "auto": a pool only for work estimated above this here (s): its start and stop cost
# 0.1-0.2 s and on a loaded machine its gain shrinks, so it must have seconds to win back
AUTO_POOL_MIN_S = 3.0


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
        here, seconds = _probe(todo, spec, cache, records, progress, total)
        todo = todo[here:]
        per_design_s = seconds / here
        n_workers = workers = min(n_workers, len(todo), _free_cpus())
        engine_used = "serial"
        if n_workers > 1 and per_design_s * len(todo) > AUTO_POOL_MIN_S:
            engine = "process"
        else:  # the rest here too, through the serial executor (progress per design)
            engine, n_workers = "serial", 1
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


def _free_cpus() -> int:
    """CPUs not kept busy by others: the CPU count less the 1-minute load average, this
    process (solving the probe) not counted; at least 1."""
    n = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average on this platform: assume idle
        return n
    return max(1, min(n, int(n - max(0.0, load - 1.0) + 0.5)))


def _store(recs, cache, records) -> None:
    for rec in recs:
        records[rec["design_hash"]] = rec
        if cache is not None:
            cache.put(rec)


def _probe(todo, spec, cache, records, progress, total) -> tuple[int, float]:
    """Solve designs of ``todo`` here, one at a time, for up to AUTO_PROBE_S seconds (at least
    one); returns how many, and the seconds they took."""
    t0 = time.perf_counter()
    done = total - len(todo)
    n = 0
    while n < len(todo) and (n == 0 or time.perf_counter() - t0 < AUTO_PROBE_S):
        _store(evaluate_batch([todo[n]], spec), cache, records)
        n += 1
        if progress is not None:
            progress(done + n, total)
    return n, time.perf_counter() - t0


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


__all__ = ["build_map", "default_cache_dir"]
