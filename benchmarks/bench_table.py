"""Force tables (issue 3): accuracy against direct solves vs resolution and build time; lookup cost.

Run: .venv/bin/python benchmarks/bench_table.py [--preset table1-a60] [--points 240] [--quick]

Accuracy: random off-grid points (p, eps = fraction * eps_max(p)), the reference is a direct
``solve(design, p, eps=...)`` (cold start). Bands:
  [0.02, 0.9] eps_max: relative |F_table / F_solve - 1|, and |r_table / r_solve - 1|
  [0.9, 1] eps_max:    |F_table - F_solve| / F_solve(0.5 eps_max) (F itself goes to 0 there)
Two pressure ranges are drawn: the working range p ~ U[1, 50] kPa and a low band p ~ logU[0.1, 1].
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from hpam_core import preset, solve
from hpam_core.infra.text import format_table
from hpam_core.table import DEFAULT_N_EPS, DEFAULT_N_P, ForceTable


def _reference(args):
    name, p, fr, fr_half = args
    d = preset(name)
    rm = solve(d, p)
    em = rm.eps
    r = solve(d, p, eps=fr * em) if fr < 1.0 else rm
    rh = solve(d, p, eps=fr_half * em)
    ok = rm.success and r.success and rh.success
    return p, fr, em, r.force_n, r.r_max_mm, r.volume_mm3, rh.force_n, ok


def reference_points(name: str, n: int, seed: int, band: str, pool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if band == "work":
        p = rng.uniform(1.0, 50.0, n)
    else:
        p = np.exp(rng.uniform(np.log(0.1), np.log(1.0), n))
    # 3/4 of the points in [0.02, 0.9], 1/4 in [0.9, 1]
    k = (3 * n) // 4
    fr = np.concatenate([rng.uniform(0.02, 0.9, k), rng.uniform(0.9, 1.0, n - k)])
    out = list(pool.map(_reference, [(name, float(a), float(b), 0.5) for a, b in zip(p, fr)],
                        chunksize=4))
    arr = np.array(out, dtype=float)
    bad = arr[:, -1] == 0
    if bad.any():
        print(f"  ({bad.sum()} reference solves failed; dropped)")
    return arr[~bad]


def errors(table: ForceTable, ref: np.ndarray) -> dict:
    p, fr, em, F, R, V, Fh, _ = ref.T
    eps = fr * em
    Ft, _, Rt = table.lookup(eps, p)
    Vt = table.volume_mm3(eps, p)
    mid = fr <= 0.9
    tail = ~mid
    return {
        "F_abs": float(np.max(np.abs(Ft[mid] - F[mid]))),
        "em": float(np.max(np.abs(table.eps_max(p) / em - 1.0))),
        "F_mid": float(np.max(np.abs(Ft[mid] / F[mid] - 1.0))),
        "F_tail": float(np.max(np.abs(Ft[tail] - np.maximum(F[tail], 0.0)) / Fh[tail])),
        "r_mid": float(np.max(np.abs(Rt[mid] / R[mid] - 1.0))),
        "r_tail": float(np.max(np.abs(Rt[tail] / R[tail] - 1.0))),
        "V": float(np.max(np.abs(Vt / V - 1.0))),
    }


def _timeit(fn, number: int = 1000, repeat: int = 100) -> tuple[float, float]:
    """(min, median) seconds per call over ``repeat`` short runs (short runs catch the quiet
    moments of a shared machine; the median says what a busy one gives)."""
    for _ in range(number // 4):
        fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        ts.append((time.perf_counter() - t0) / number)
    return float(np.min(ts)), float(np.median(ts))


def lookup_cost(table: ForceTable, batch: int = 16) -> tuple[float, float]:
    """(min, median) seconds per muscle of lookup for a batch of ``batch`` muscles."""
    rng = np.random.default_rng(1)
    p = rng.uniform(0.0, table.p_kpa_max, batch)
    eps = rng.uniform(-0.01, 1.1, batch) * table.eps_max(p)
    tmin, tmed = _timeit(lambda: table.lookup(eps, p))
    return tmin / batch, tmed / batch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--preset", default="table1-a60")
    ap.add_argument("--points", type=int, default=240, help="working-range points (>= 200)")
    ap.add_argument("--low-points", type=int, default=40, help="low-pressure points")
    ap.add_argument("--quick", action="store_true", help="fewer resolutions")
    ap.add_argument("--ref-cache", help="npz file to keep the reference solves in (reused)")
    ap.add_argument("--grids", help="resolutions to compare, e.g. 12x16,24x32")
    ap.add_argument("--repeats", type=int, default=2, help="builds per resolution (best time)")
    args = ap.parse_args()
    d = preset(args.preset)
    print(f"== force table benchmark, preset {args.preset} ({os.cpu_count()} CPUs)")
    t0 = time.perf_counter()
    key = f"{d.design_hash()}-{args.points}-{args.low_points}"
    cached = None
    if args.ref_cache and os.path.exists(args.ref_cache):
        with np.load(args.ref_cache, allow_pickle=False) as z:
            if str(z["key"]) == key:
                cached = (z["work"], z["low"])
    if cached is None:
        with ProcessPoolExecutor(max_workers=os.cpu_count()) as pool:
            ref_w = reference_points(args.preset, args.points, 0, "work", pool)
            ref_l = reference_points(args.preset, args.low_points, 1, "low", pool)
        if args.ref_cache:
            np.savez(args.ref_cache, key=np.array(key), work=ref_w, low=ref_l)
    else:
        ref_w, ref_l = cached
    print(f"reference: {len(ref_w)} points p in [1, 50] kPa + {len(ref_l)} in [0.1, 1] kPa, "
          f"direct solves in {time.perf_counter() - t0:.1f} s")

    resolutions = [(8, 8), (12, 16), (12, 24), (DEFAULT_N_P, DEFAULT_N_EPS), (24, 32), (40, 64)]
    if args.quick:
        resolutions = [(12, 16), (DEFAULT_N_P, DEFAULT_N_EPS)]
    if args.grids:
        resolutions = [tuple(int(x) for x in g.split("x")) for g in args.grids.split(",")]
    resolutions = list(dict.fromkeys(resolutions))
    rows = []
    for n_p, n_eps in resolutions:
        times = []
        for _ in range(max(1, args.repeats)):
            t1 = time.perf_counter()
            tab = ForceTable.build(d, n_p=n_p, n_eps=n_eps)
            times.append(time.perf_counter() - t1)
        ew, el = errors(tab, ref_w), errors(tab, ref_l)
        default = " *" if (n_p, n_eps) == (DEFAULT_N_P, DEFAULT_N_EPS) else ""
        rows.append([f"{n_p}x{n_eps}{default}", min(times), 100 * ew["F_mid"], 100 * ew["F_tail"],
                     100 * ew["r_mid"], 100 * ew["r_tail"], 100 * ew["V"], 100 * ew["em"],
                     100 * el["F_mid"], el["F_abs"], 100 * el["F_tail"], 100 * el["r_mid"]])
    print("\naccuracy (max errors in %) vs resolution (n_p pressures x n_eps contractions; "
          f"* = default) and build time (best of {args.repeats}, s)")
    print("targets: F_mid <= 0.5 (relative, [0.02, 0.9] eps_max), F_tail <= 0.5 (of F(0.5 eps_max),"
          " [0.9, 1] eps_max), r_max the same; low = p in [0.1, 1] kPa (low_F_absN: max |error| in N)")
    print(format_table(["grid", "build_s", "F_mid", "F_tail", "r_mid", "r_tail", "V", "eps_max",
                        "low_F_mid", "low_F_absN", "low_F_tail", "low_r_mid"], rows))

    print("\ndefault build (n_p x n_eps = "
          f"{DEFAULT_N_P} x {DEFAULT_N_EPS}, {os.cpu_count()} worker processes), best of 2:")
    rows = []
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        times = []
        for _ in range(2):
            t1 = time.perf_counter()
            ForceTable.build(preset(name))
            times.append(time.perf_counter() - t1)
        rows.append([name, min(times), max(times)])
    print(format_table(["preset", "best_s", "worst_s"], rows))

    tab = ForceTable.build(d)
    a, b = np.random.rand(16), np.random.rand(16)
    op_min, op_med = _timeit(lambda: a + b)
    lmin, lmed = lookup_cost(tab)
    print(f"\nlookup (F, dF/deps, r_max together) for a batch of 16 muscles: "
          f"{lmin * 1e6:.2f} us per muscle at best, {lmed * 1e6:.2f} median "
          f"({16 * lmin * 1e6:.1f} / {16 * lmed * 1e6:.1f} us per call); target <= 2 us per muscle")
    print(f"  (machine speed: one 16-element numpy add costs {op_min * 1e6:.2f} us at best, "
          f"{op_med * 1e6:.2f} median; load average {os.getloadavg()[0]:.1f})")
    e16, p16 = np.full(16, 0.1), np.full(16, 20.0)
    vmin, vmed = _timeit(lambda: tab.volume_mm3(e16, p16))
    print(f"volume_mm3, batch of 16: {vmin / 16 * 1e6:.2f} us per muscle at best, "
          f"{vmed / 16 * 1e6:.2f} median")
    return 0


if __name__ == "__main__":
    sys.exit(main())
