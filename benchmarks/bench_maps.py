"""Design-space maps (issue 14): designs per second by engine, and a large map's wall time.

Run: .venv/bin/python benchmarks/bench_maps.py [--n 240] [--n-large 10000] [--skip-large]
     .venv/bin/python benchmarks/bench_maps.py --engine-table [--sizes 2,32,400,10000]

``--engine-table`` (issue 25): the engine a user gets, start-up included, by map size: designs/s
of ``auto`` (the default), serial, the process pool and a Dask LocalCluster (2 workers each) at
each size, every engine on the same designs; a cheap design (N = 4 joints, one pressure, one
contraction: ~0.04 s a design) so that 10,000 designs fit. Each build opens its own executor, as
``hpam map build`` does, and starts cold (hpam_core's memo caches cleared, as in a fresh
process); ``--repeat`` runs per size (``--big-repeat`` at 10,000), the median counts; auto and
serial run one after the other in each repeat, in alternating order, and ``auto / serial`` is
the median of those pairs' ratios (a ratio under the same load, the figure to read on a loaded
machine); ``--engines`` skips some (e.g. Dask at 10,000). ``auto / serial`` must be >= 1
(within the machine's noise) at every size. The pool's start and stop is measured first (what
``POOL_START_S`` stands for). Other work shares the cores: the load is printed.

Designs: a Latin-hypercube sample over h/r in [1, 5], alpha in [0, 150] deg, t in [0, 1.5] mm,
fiber count in [20, 100], fiber diameter in [0.05, 0.1] mm and r in [10, 30] mm (the Table 1
design otherwise, N = 30), each evaluated at 20 and 50 kPa: eps_max and F at eps = 0.02, 0.05,
0.10, 0.15 (the default MapSpec). No cache, so every design is solved.

Engines, in one run on the same designs: serial (this process), a process pool of 2, Dask
LocalCluster with 1 and with 2 worker processes. Workers are started and warmed up (imports,
first solves) before the clock starts; their start-up time is printed separately. The engines
run in turn ``--repeat`` times and the best time of each counts. The ratio
Dask 2 workers / 1 worker is the scaling on this 2-core machine (other processes share it:
the load average is printed).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hpam_core import preset
from hpam_core.infra.executors import open_executor
from hpam_core.infra.text import format_table
from hpam_core.maps import MapSpec, build_map, sample

RANGES = {"h_over_r": (1.0, 5.0), "alpha_deg": (0.0, 150.0), "t_mm": (0.0, 1.5),
          "n_fibers": (20, 100), "fiber_diameter_mm": (0.05, 0.1), "r_mm": (10.0, 30.0)}


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


ENGINES = (("serial", "serial", 1), ("process pool x2", "process", 2),
           ("Dask LocalCluster x1", "dask", 1), ("Dask LocalCluster x2", "dask", 2))


def _proc_cpu(pid: int) -> float:
    """utime + stime (s) of a live process, from /proc (Linux)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def worker_pids(ex) -> list[int]:
    if ex.engine == "serial":
        return []
    if ex.engine == "process":
        from hpam_core.infra.pool import worker_pids

        return worker_pids(ex)  # the pool's worker processes
    return list(ex.client.run(os.getpid).values())


def cpu_now(ex) -> tuple[float, float]:
    """(CPU s of the workers, CPU s of this process: the client, and LocalCluster's scheduler)."""
    me = sum(os.times()[:2])
    return sum(_proc_cpu(p) for p in worker_pids(ex)), me


TABLE_ENGINES = ("auto", "serial", "process", "dask")


def clear_solver_caches() -> int:
    """Empty hpam_core's in-process memo caches (functools.lru_cache): every build then starts
    cold, as a fresh ``hpam map build`` does. Without this the engine run first at a size paid
    for the caches the in-process engines after it used (on main the table ran auto first or
    after Dask's teardown in most repeats: auto / serial read 0.87-0.90 for the same work)."""
    import functools
    import gc

    n = 0
    for obj in gc.get_objects():
        if (isinstance(obj, functools._lru_cache_wrapper)
                and getattr(obj, "__module__", "").startswith("hpam_core")):
            obj.cache_clear()
            n += 1
    return n


def pool_start_s(workers: int, repeat: int = 5) -> float:
    """Median wall time (s) of opening a pool of ``workers``, one trivial task per worker back,
    closing it: the cost hpam_core.maps.run.POOL_START_S stands for."""
    import statistics

    from hpam_core.infra.pool import worker_pool

    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        with worker_pool(workers) as ex:
            [f.result() for f in [ex.submit(os.getpid) for _ in range(2 * workers)]]
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def engine_table(sizes: list[int], engines: list[str], repeat: int, workers: int = 2,
                 big_engines: list[str] | None = None, n_joints: int = 4,
                 big_repeat: int = 1) -> None:
    """designs/s of each engine at each size (see the module docstring)."""
    import statistics

    spec = MapSpec(p_kpa=(50.0,), eps=(0.05,))
    base = preset("table1-a60").with_(n_joints=n_joints)
    print(f"engine table: N = {base.n_joints}, p = {list(spec.p_kpa)} kPa, eps = "
          f"{list(spec.eps)}, {workers} workers, every build cold (caches cleared); "
          f"load {load()}")
    print(f"pool start s (open, {workers} workers' first results, close; median of 5): "
          f"{pool_start_s(workers):.3f} (hpam_core.maps.run.POOL_START_S = "
          f"{__import__('hpam_core.maps.run', fromlist=['x']).POOL_START_S})")
    ranges = {"h_over_r": (1.0, 5.0), "alpha_deg": (0.0, 150.0)}
    # this process's one-time costs (BLAS pinning, imports, first solves) before any clock
    build_map(sample(base, ranges, 2, seed=12345), spec, engine="serial", cache_dir=False)
    rows = []
    for n in sizes:
        designs = sample(base, ranges, n, seed=n)
        use = engines if big_engines is None or n < 10000 else big_engines
        times: dict[str, list[float]] = {}
        used, ref, pairs = {}, None, []
        for r in range(repeat if n < 10000 else big_repeat):
            # auto and serial adjacent, their order alternating (the ratio of each pair is
            # taken under the same load), then the other engines
            pair = [e for e in ("auto", "serial") if e in use]
            order = (pair if r % 2 == 0 else pair[::-1]) + [e for e in use if e not in pair]
            t_pair = {}
            for eng in order:
                clear_solver_caches()
                t0 = time.perf_counter()
                m = build_map(designs, spec, engine=eng, workers=workers, cache_dir=False)
                dt = time.perf_counter() - t0
                times.setdefault(eng, []).append(dt)
                t_pair[eng] = dt
                used[eng] = f"{m.meta['engine']} x{m.meta['workers']}"
                ref = m if ref is None else ref
                assert m.equals(ref), (n, eng)  # every engine, the same map
                print(f"  {n} designs, {eng}: {dt:.2f} s ({used[eng]}; load {load()})",
                      flush=True)
            if "auto" in t_pair and "serial" in t_pair:
                pairs.append(t_pair["serial"] / t_pair["auto"])
        rate = {e: n / statistics.median(t) for e, t in times.items()}
        rows.append([n] + [rate.get(e, float("nan")) for e in TABLE_ENGINES]
                    + [statistics.median(pairs) if pairs else float("nan"),
                       min(pairs) if pairs else float("nan"), len(pairs),
                       used.get("auto", "-")])
    print(format_table(["designs"] + [f"{e} des/s" for e in TABLE_ENGINES]
                       + ["auto / serial (median of pairs)", "worst pair", "pairs",
                          "auto ran"], rows))
    print("des/s: designs / median wall s of the engine's builds (each opens its own executor, "
          "as hpam map build does); auto / serial: serial s / auto s of the two run one after "
          "the other under the same load")
    print(f"load average after: {load()}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine-table", action="store_true",
                    help="only the table of engines by map size (issue 25)")
    ap.add_argument("--sizes", default="2,32,400,10000", help="map sizes of --engine-table")
    ap.add_argument("--engines", default=",".join(TABLE_ENGINES),
                    help="engines of --engine-table")
    ap.add_argument("--big-engines", default=None,
                    help="engines at 10,000 designs and more (default: --engines)")
    ap.add_argument("--n-joints", type=int, default=4, help="N of --engine-table's designs")
    ap.add_argument("--big-repeat", type=int, default=1,
                    help="--engine-table runs per engine at 10,000 designs and more")
    ap.add_argument("--n", type=int, default=240, help="designs per engine")
    ap.add_argument("--n-large", type=int, default=10000, help="designs of the large map")
    ap.add_argument("--skip-large", action="store_true", help="skip the large map")
    ap.add_argument("--batch", type=int, default=4, help="designs per task")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs; the best counts")
    args = ap.parse_args()
    if args.engine_table:
        engine_table([int(x) for x in args.sizes.split(",")], args.engines.split(","),
                     args.repeat, big_engines=args.big_engines.split(",")
                     if args.big_engines else None, n_joints=args.n_joints,
                     big_repeat=args.big_repeat)
        return 0

    spec = MapSpec()
    base = preset("table1-a60")
    designs = sample(base, RANGES, args.n, seed=args.seed)
    print(f"{args.n} designs (LHS over {', '.join(RANGES)}), N = {base.n_joints}, "
          f"p = {list(spec.p_kpa)} kPa, F at eps = {list(spec.eps)}; batch {args.batch}")
    print(f"load average before: {load()}")
    rows, maps = [], {}
    with contextlib.ExitStack() as stack:
        executors = {}
        for name, engine, workers in ENGINES:
            t0 = time.perf_counter()
            ex = stack.enter_context(open_executor(engine, workers=workers))
            build_map(designs[:2 * workers], spec, executor=ex, cache_dir=False)  # warm-up
            executors[name] = (ex, time.perf_counter() - t0)
        best = {name: float("inf") for name in executors}
        cpu = {name: (float("inf"), float("inf")) for name in executors}
        for rep in range(args.repeat):  # interleaved, best of: the others' load comes and goes
            for name, (ex, _) in executors.items():
                w0, c0 = cpu_now(ex)
                t1 = time.perf_counter()
                maps[name] = build_map(designs, spec, executor=ex, cache_dir=False,
                                       batch=args.batch)
                dt = time.perf_counter() - t1
                w1, c1 = cpu_now(ex)
                best[name] = min(best[name], dt)
                cpu[name] = min(cpu[name], (w1 - w0, c1 - c0))
                print(f"  run {rep + 1} {name}: {dt:.2f} s (load {load()})", flush=True)
    for name, (ex, t_start) in executors.items():
        m, dt = maps[name], best[name]
        failed = int((~m.columns["ok"]).sum())
        w, c = cpu[name]
        busy = w + c if ex.engine == "serial" else w  # CPU seconds that did the solves
        ideal = (1 if ex.engine == "serial" else m.meta["workers"]) * args.n / busy
        rows.append([name, dt, args.n / dt, m.meta["solves"] / dt, t_start, failed,
                     1e3 * busy / args.n, 1e3 * c / args.n, ideal])
    base_rate = rows[0][2]
    for r in rows:
        r.insert(3, r[2] / base_rate)
    print(format_table(["engine", "seconds", "designs/s", "x serial", "solves/s", "start s",
                        "failed rows", "worker ms/des", "client ms/des", "idle des/s"], rows))
    print("worker ms/des: CPU time of the solving processes per design (serial: this process); "
          "client ms/des: this process's CPU (client, LocalCluster scheduler); idle des/s: "
          "workers / worker CPU per design, the rate with a core per worker to itself")
    same = all(m.equals(maps["serial"]) for m in maps.values())
    d1, d2 = rows[2][2], rows[3][2]
    i1, i2 = rows[2][-1], rows[3][-1]
    print(f"Dask 2 workers / 1 worker: {d2 / d1:.2f}x wall (target >= 1.8), {i2 / i1:.2f}x by "
          f"CPU time per design; all engines' maps identical: {same}")
    print(f"load average after: {load()}")

    if not args.skip_large:
        big = sample(base, RANGES, args.n_large, seed=args.seed + 1)
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            m = build_map(big, spec, engine="auto", workers=2, cache_dir=tmp, batch=args.batch)
            dt = time.perf_counter() - t0
            path = m.save(os.path.join(tmp, "big.parquet"))
            size = path.stat().st_size / 1e6
            t1 = time.perf_counter()
            again = build_map(big, spec, engine="auto", workers=2, cache_dir=tmp)
            dt_again = time.perf_counter() - t1
        failed = int((~m.columns["ok"]).sum())
        print(format_table(
            ["designs", "engine", "wall s", "designs/s", "rows", "failed rows", "parquet MB",
             "repeat s"],
            [[args.n_large, f"{m.meta['engine']} x{m.meta['workers']}", dt, args.n_large / dt,
              len(m), failed, size, dt_again]]))
        print(f"repeat evaluated {again.meta['evaluated']} designs (all from the cache); "
              f"load average after: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
