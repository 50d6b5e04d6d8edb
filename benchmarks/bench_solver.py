"""Solver benchmark (issue 2): accuracy against the closed form, solver error, speed vs SLSQP.

    python benchmarks/bench_solver.py            # all sections
    python benchmarks/bench_solver.py --section speed

Sections
  accuracy  straight fiber (alpha = 0, t = 0, no bending) against hpam_core.model.reference: error of
            eps_max vs N (N = 11 ... 241) with the time per solve, the observed order, and the
            Richardson accurate mode.
  solver    at N = 30, Table 1 designs: first/second-order conditions, and the change of the
            answer when tolerances are tightened or the start is moved (solver error, separate
            from discretisation error).
  speed     max-contraction solve of Table 1 alpha = 60 at N = 30, newton vs slsqp in the same run
            (medians), over several pressures (how often the baseline fails), and 64-height sweeps.
            Measured (issue 24, load 9-15 on 2 cores: the times are ~10x an idle machine's, the
            ratios hold): newton solve 45.7 ms, max_contraction with its branch check 92.3 ms,
            SLSQP (FD jac) 16514 ms: 362x and 179x; |eps - ref| 6.5e-12. The check is a second
            Newton solve (the half-stroke height); both are dominated by the energy's
            Hessian evaluations (numpy on 29 links): the 1 ms aim is not met.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from hpam_core import max_contraction, paper_design, preset, solve, sweep
from hpam_core.model import reference
from hpam_core.solver.accurate import richardson


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def accuracy():
    print("== accuracy: straight fiber eps_max vs closed form (bending-free, t = 0)")
    Ns = (11, 21, 30, 31, 41, 61, 121, 241)
    print(f"{'h/r':>4} {'N':>4} {'eps_max':>10} {'error':>11} {'err*(N-1)^2':>12} {'ms/solve':>9}")
    worst30 = 0.0
    for x in (1.0, 2.0, 4.0):
        exact = reference.eps_max(x)
        errs = []
        for N in Ns:
            d = paper_design(x, 0.0, fiber_bending=False, n_joints=N)
            t, r = timed(lambda d=d: solve(d, 1.0), 3 if N <= 61 else 1)
            assert r.success, r.message
            err = r.eps - exact
            errs.append(err)
            if N == 30:
                worst30 = max(worst30, abs(err))
            print(f"{x:>4g} {N:>4} {r.eps:>10.6f} {err:>11.3e} {err * (N - 1) ** 2:>12.5f} {1e3 * t:>9.2f}")
        order = -math.log(abs(errs[-1] / errs[-2])) / math.log((Ns[-1] - 1) / (Ns[-2] - 1))
        print(f"     observed order between N = {Ns[-2]} and {Ns[-1]}: {order:.3f} (expected 2)")
    print(f"worst |error| at N = 30 (the paper's N): {worst30:.2e} (target <= 5e-4)")
    print("\n== accurate mode: Richardson extrapolation over N (two solves)")
    print(f"{'h/r':>4} {'N pair':>9} {'error':>11} {'ms':>8}   vs N=241 {'error':>10} {'ms':>8}")
    for x in (1.0, 2.0, 4.0):
        exact = reference.eps_max(x)
        d = paper_design(x, 0.0, fiber_bending=False)
        t241, r241 = timed(lambda d=d: solve(d.with_(n_joints=241), 1.0), 1)
        for pair in ((21, 41), (31, 61)):
            t, r = timed(lambda d=d, pair=pair: richardson(d, 1.0, n_joints=pair), 3)
            print(
                f"{x:>4g} {pair!s:>9} {r.eps - exact:>11.2e} {1e3 * t:>8.1f}   "
                f"{'':>8} {r241.eps - exact:>10.2e} {1e3 * t241:>8.1f}"
            )
    print("force at eps = 0.05, p = 1 kPa, r = 10 mm: relative error")
    print(f"{'h/r':>4} {'N=31':>11} {'Richardson(31,61)':>18}")
    for x in (1.0, 2.0, 4.0):
        d = paper_design(x, 0.0, fiber_bending=False)
        F = reference.force_n(x, 0.05, 1.0, 10.0)
        print(
            f"{x:>4g} {solve(d, 1.0, eps=0.05).force_n / F - 1:>11.2e} "
            f"{richardson(d, 1.0, eps=0.05).force_n / F - 1:>18.2e}"
        )


def solver_error():
    print("\n== solver error at N = 30 (separate from discretisation error)")
    print(
        f"{'design':>12} {'p_kpa':>6} {'eps':>6} {'stationarity':>12} {'link resid':>10} "
        f"{'tangent max eig':>15} {'d(eps) tight':>12} {'dF/F tight':>11} {'dF/F moved':>11}"
    )
    rng = np.random.default_rng(0)
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        d = preset(name)
        for p in (10.0, 50.0):
            for eps in (None, 0.05):
                base = solve(d, p, eps=eps, options={"eig": True})
                tight = solve(d, p, eps=eps, options={"tol": 1e-12, "ctol": 1e-13, "eig": True})
                P = base.joints.copy()
                P[1:-1] += rng.normal(scale=0.3, size=P[1:-1].shape)  # ~0.15 link lengths
                moved = solve(d, p, eps=eps, x0=P)
                assert base.success and tight.success and moved.success
                dF_t = abs(tight.force_n - base.force_n) / max(abs(base.force_n), 1e-300)
                dF_m = abs(moved.force_n - base.force_n) / max(abs(base.force_n), 1e-300)
                print(
                    f"{name:>12} {p:>6g} {'max' if eps is None else eps:>6} "
                    f"{base.stationarity:>12.1e} {base.constraint_residual:>10.1e} "
                    f"{base.tangent_max_eig:>15.2e} {abs(tight.eps - base.eps):>12.1e} "
                    f"{dF_t if eps else 0:>11.1e} {dF_m if eps else abs(moved.eps - base.eps):>11.1e}"
                )
    print("(tangent max eig < 0: strict local maximum; 'moved' for max rows is d(eps))")


def speed():
    print("\n== speed: max-contraction solve, Table 1 alpha = 60, N = 30 (medians, same run)")
    d = preset("table1-a60")
    tn, rn = timed(lambda: solve(d, 50.0), 31)
    # the public maximum contraction: the free-height solve plus its branch check (the fixed
    # height at half the stroke, hpam_core.continuation.branch._pulls_below)
    tm, rm = timed(lambda: max_contraction(d, 50.0), 31)
    ts, rs = timed(lambda: solve(d, 50.0, method="slsqp"), 3)
    tx, rx = timed(lambda: solve(d, 50.0, method="slsqp", options={"jac": "exact"}), 7)
    ref = solve(d, 50.0, options={"tol": 1e-12})
    print(f"{'method':>26} {'median ms':>10} {'|eps - ref|':>12} {'nfev':>6} {'success':>8} "
          f"{'slsqp / this':>12}")
    for name, t, r in (
        ("newton (solve)", tn, rn),
        ("max_contraction (checked)", tm, rm),
        ("slsqp (paper: FD jac)", ts, rs),
        ("slsqp (exact jac)", tx, rx),
    ):
        print(
            f"{name:>26} {1e3 * t:>10.2f} {abs(r.eps - ref.eps):>12.1e} {r.nfev:>6} "
            f"{r.success!s:>8} {ts / t:>11.0f}x"
        )
    print("(targets: newton <= 5 ms; >= 50x faster than the slsqp baseline; issue 24: 1 ms)")

    print("\n-- over designs and pressures (max contraction; slsqp = the paper's recipe)")
    print(
        f"{'design':>12} {'p_kpa':>6} {'newton ms':>10} {'slsqp ms':>9} {'ratio':>6} "
        f"{'exact-jac ms':>12} {'ratio':>6} {'slsqp ok':>8} {'|d eps|':>9}"
    )
    ratios, ratios_x, fails, n = [], [], 0, 0
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        dd = preset(name)
        for p in (5.0, 20.0, 50.0, 100.0, 200.0):
            tn_, rn_ = timed(lambda dd=dd, p=p: solve(dd, p), 5)
            ts_, rs_ = timed(lambda dd=dd, p=p: solve(dd, p, method="slsqp"), 1)
            tx_, rx_ = timed(
                lambda dd=dd, p=p: solve(dd, p, method="slsqp", options={"jac": "exact"}), 1
            )
            n += 1
            ok = rs_.success and abs(rs_.eps - rn_.eps) < 1e-6
            if ok:
                ratios.append(ts_ / tn_)
            else:
                fails += 1
            if rx_.success:
                ratios_x.append(tx_ / tn_)
            print(
                f"{name:>12} {p:>6g} {1e3 * tn_:>10.2f} {1e3 * ts_:>9.1f} {ts_ / tn_:>6.0f} "
                f"{1e3 * tx_:>12.1f} {tx_ / tn_:>6.0f} {ok!s:>8} {abs(rs_.eps - rn_.eps):>9.1e}"
            )
    print(
        f"baseline failed (no success or eps off by > 1e-6) in {fails} / {n} cases; "
        f"median speed-up where it converged: {statistics.median(ratios):.0f}x "
        f"(against the exact-gradient variant: {statistics.median(ratios_x):.0f}x)"
    )

    print("\n-- 64-height sweeps (h_max -> h_min, warm starts), N = 30")
    print(f"{'design':>12} {'p_kpa':>6} {'median ms':>10} {'iterations':>10}")
    for name in ("table1-a60", "table1-a90", "table1-a120"):
        t, s = timed(lambda name=name: sweep(preset(name), 50.0, 64), 5)
        print(f"{name:>12} {50:>6} {1e3 * t:>10.1f} {s.total_iterations:>10}")
    print("(target <= 100 ms)")


SECTIONS = {"accuracy": accuracy, "solver": solver_error, "speed": speed}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--section", choices=sorted(SECTIONS), action="append")
    args = ap.parse_args(argv)
    for name in args.section or list(SECTIONS):
        SECTIONS[name]()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
